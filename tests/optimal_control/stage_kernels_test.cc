// The Riccati QP's small-matrix kernels (optimal_control/stage_kernels.h) against Eigen on
// random blocks: every output row count 0..21 (the fixed ones 4, 8, 12, 16, 20 and the
// run-time loop), with and without the column / row selections, α = ±1, leading dimensions
// larger than the block; the Cholesky factor and its triangular solves against Eigen's LLT, and
// a non-positive pivot refused; the symmetrisation from the lower triangle and its finiteness
// check.
#include "optimal_control/stage_kernels.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <limits>
#include <random>
#include <vector>

namespace softmpc {
namespace {

using namespace stage_kernels;

TEST(RiccatiStageKernels, ProductsMatchEigen) {
  std::mt19937 gen(7);
  for (int M = 0; M <= 21; ++M) {
    for (int K : {0, 1, 5, 12, 16}) {
      for (int n : {1, 4, 16}) {
        for (double alpha : {1.0, -1.0}) {
          // A: (M + 3) × (K + 2) storage, its columns selected by ia; B: (K + 4) × n storage,
          // its rows selected by ib.
          const Eigen::MatrixXd As = Eigen::MatrixXd::Random(M + 3, K + 2);
          const Eigen::MatrixXd Bs = Eigen::MatrixXd::Random(K + 4, n);
          std::vector<int> ia(K), ib(K);
          for (int p = 0; p < K; ++p) {
            ia[p] = std::uniform_int_distribution<int>(0, K + 1)(gen);
            ib[p] = std::uniform_int_distribution<int>(0, K + 3)(gen);
          }
          Eigen::MatrixXd A(M, K), Ap(M, K), B(K, n), Bp(K, n);
          for (int p = 0; p < K; ++p) {
            A.col(p) = As.col(ia[p]).head(M), Ap.col(p) = As.col(p).head(M);
            B.row(p) = Bs.row(ib[p]), Bp.row(p) = Bs.row(p);
          }
          const Eigen::MatrixXd C0 = Eigen::MatrixXd::Random(M + 2, n);
          auto check = [&](auto run, const Eigen::MatrixXd& expected_product) {
            Eigen::MatrixXd C = C0;
            run(C.data());
            Eigen::MatrixXd expected = C0;
            expected.topRows(M) += alpha * expected_product;
            EXPECT_LT((C - expected).lpNorm<Eigen::Infinity>(), 1e-13)
                << "M " << M << " K " << K << " n " << n << " alpha " << alpha;
          };
          const int ldc = M + 2, lda = M + 3, ldb = K + 4;
          check([&](double* c) {
            AddProduct<true, true>(M, c, ldc, As.data(), lda, ia.data(), Bs.data(), ldb,
                                   ib.data(), K, n, alpha);
          }, A * B);
          check([&](double* c) {
            AddProduct<false, false>(M, c, ldc, As.data(), lda, nullptr, Bs.data(), ldb,
                                     nullptr, K, n, alpha);
          }, Ap * Bp);
          check([&](double* c) {
            AddProduct<true, false>(M, c, ldc, As.data(), lda, ia.data(), Bs.data(), ldb,
                                    nullptr, K, n, alpha);
          }, A * Bp);
          check([&](double* c) {
            AddProduct<false, true>(M, c, ldc, As.data(), lda, nullptr, Bs.data(), ldb,
                                    ib.data(), K, n, alpha);
          }, Ap * B);
        }
      }
    }
    // Mᵀ x by dot products: M is (K + 1) × M storage, m = K rows used.
    for (int K : {0, 3, 16}) {
      const Eigen::MatrixXd Ms = Eigen::MatrixXd::Random(K + 1, M);
      const Eigen::VectorXd x = Eigen::VectorXd::Random(K);
      Eigen::VectorXd y = Eigen::VectorXd::Random(M);
      const Eigen::VectorXd expected = y - Ms.topRows(K).transpose() * x;
      AddTransposedProduct(K, M, Ms.data(), K + 1, x.data(), y.data(), -1.0);
      EXPECT_LT((y - expected).lpNorm<Eigen::Infinity>(), 1e-13) << "M " << M << " K " << K;
    }
  }
}

TEST(RiccatiStageKernels, CholeskyAndSolvesMatchEigenLlt) {
  for (int n = 0; n <= 9; ++n) {
    const Eigen::MatrixXd G = Eigen::MatrixXd::Random(n, n);
    const Eigen::MatrixXd H = G * G.transpose() + 0.1 * Eigen::MatrixXd::Identity(n, n);
    Eigen::MatrixXd L = Eigen::MatrixXd::Constant(n, n, 7.0);  // strict upper left as it is
    Eigen::VectorXd inv(n);
    ASSERT_TRUE(Cholesky(n, H.data(), n, L.data(), n, inv.data())) << n;
    const Eigen::LLT<Eigen::MatrixXd> llt(H);
    const Eigen::MatrixXd Le = llt.matrixL();
    EXPECT_LT((Eigen::MatrixXd(L.triangularView<Eigen::Lower>()) - Le).lpNorm<Eigen::Infinity>(),
              1e-12)
        << n;
    const Eigen::MatrixXd X0 = Eigen::MatrixXd::Random(n, 3);
    Eigen::MatrixXd X = X0;
    EXPECT_LT((inv - Le.diagonal().cwiseInverse()).lpNorm<Eigen::Infinity>(), 1e-12) << n;
    LowerSolve(n, L.data(), n, inv.data(), X.data(), n, 3);
    EXPECT_LT((Le * X - X0).lpNorm<Eigen::Infinity>(), 1e-12) << n;
    Eigen::VectorXd x = X0.col(0);
    UpperSolve(n, L.data(), n, inv.data(), x.data());
    EXPECT_LT((Le.transpose() * x - X0.col(0)).lpNorm<Eigen::Infinity>(), 1e-12) << n;
  }
  // Indefinite and NaN: refused.
  Eigen::Matrix2d H;
  H << 1, 2, 2, 1;
  Eigen::Matrix2d L;
  Eigen::Vector2d inv;
  EXPECT_FALSE(Cholesky(2, H.data(), 2, L.data(), 2, inv.data()));
  H(1, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(Cholesky(2, H.data(), 2, L.data(), 2, inv.data()));
  // The same at the unrolled size 4, the failing pivot last.
  Eigen::Matrix4d H4 = Eigen::Matrix4d::Identity();
  H4(3, 2) = H4(2, 3) = 2;
  Eigen::Matrix4d L4;
  Eigen::Vector4d inv4;
  EXPECT_FALSE(Cholesky(4, H4.data(), 4, L4.data(), 4, inv4.data()));
  H4(3, 2) = H4(2, 3) = 0;
  H4(3, 3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(Cholesky(4, H4.data(), 4, L4.data(), 4, inv4.data()));
  H4(3, 3) = 1;
  EXPECT_TRUE(Cholesky(4, H4.data(), 4, L4.data(), 4, inv4.data()));
}

TEST(RiccatiStageKernels, SymmetrizeFromLowerMirrorsAndChecksFiniteness) {
  for (int M = 0; M <= 17; ++M) {
    const int ld = M + 2;
    Eigen::MatrixXd C = Eigen::MatrixXd::Random(ld, M);
    const Eigen::MatrixXd lower = C.topRows(M).triangularView<Eigen::Lower>();
    ASSERT_TRUE(SymmetrizeFromLower(M, C.data(), ld)) << M;
    if (M == 0) continue;
    const Eigen::MatrixXd expected = lower + lower.transpose() -
                                     Eigen::MatrixXd(lower.diagonal().asDiagonal());
    EXPECT_EQ((C.topRows(M) - expected).cwiseAbs().maxCoeff(), 0.0) << M;
    // A non-finite entry anywhere in the lower triangle (diagonal included) is reported; one in
    // the strict upper triangle is overwritten, so it is not.
    for (double bad : {std::numeric_limits<double>::infinity(),
                       std::numeric_limits<double>::quiet_NaN()}) {
      for (int i = 0; i < M; ++i) {
        Eigen::MatrixXd D = expected;
        D(i, i / 2) = bad;  // row i ≥ column i / 2: lower triangle
        EXPECT_FALSE(SymmetrizeFromLower(M, D.data(), M)) << M << " " << i;
        if (i + 1 < M) {
          D = expected;
          D(i, i + 1) = bad;  // strict upper
          EXPECT_TRUE(SymmetrizeFromLower(M, D.data(), M)) << M << " " << i;
          EXPECT_EQ(D(i, i + 1), expected(i + 1, i));
        }
      }
    }
  }
}

}  // namespace
}  // namespace softmpc
