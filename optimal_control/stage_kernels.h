// Small dense products for the Riccati QP's stage blocks (issue 29): C += A B on column-major
// data with the output's row count a compile-time constant for the stage sizes that occur
// (4, 8, 12, 16, 20; any other count takes the same loop with a run-time count), the inner
// dimension and the column count at run time, and optionally a column selection of A and a
// row selection of B (the structural zeros of the dynamics: only A's nonzero rows take part).
//
// Why not Eigen's products: on these blocks (16 × 12 × 16, 4 × 16 × 16, …) of dynamic size
// Eigen runs its general blocked GEMM, whose packing and blocking cost more than the
// multiply-adds; here one output column is held in registers over the whole inner dimension
// (16 doubles: 8 SSE2 or 4 AVX2 registers) and A's columns are streamed, so there is no
// packing, no temporary and no call overhead beyond the loop. The loads and multiply-adds are
// Eigen's SIMD packets for the target (the portable default SSE2, two doubles; with
// -DSOFTMPC_NATIVE=ON AVX2 and FMA where the machine has them, four). The sum order over the
// inner dimension is the natural one, p = 0, 1, …, K − 1.
#pragma once

#include <Eigen/Core>
#include <cmath>

namespace softmpc {
namespace stage_kernels {

// C(0:M, j) += Σ_p A(:, ia ? ia[p] : p) · α B(ib ? ib[p] : p, j) for j < n, p < K (α = ±1 in
// the solver, so α B is exact).
// Column-major with leading dimensions ldc, lda, ldb; C must not alias A or B.
template <int M, bool kIndexA, bool kIndexB>
inline void AddProductFixed(double* c, int ldc, const double* a, int lda, const int* ia,
                            const double* b, int ldb, const int* ib, int K, int n, double alpha) {
  // Eigen's SIMD packets (SSE2: 2 doubles, AVX: 4, the largest that divides M; pmadd is an FMA
  // where the target has one): the column of C in kPackets registers, unaligned loads, stores.
  using Packet = typename Eigen::internal::find_best_packet<double, M>::type;
  constexpr int kSize = Eigen::internal::unpacket_traits<Packet>::size;
  static_assert(M % kSize == 0, "the fixed row counts are multiples of the packet size");
  constexpr int kPackets = M / kSize;
  for (int j = 0; j < n; ++j) {
    double* cj = c + static_cast<long>(ldc) * j;
    const double* bj = b + static_cast<long>(ldb) * j;
    Packet acc[kPackets];
    for (int i = 0; i < kPackets; ++i) acc[i] = Eigen::internal::ploadu<Packet>(cj + i * kSize);
    for (int p = 0; p < K; ++p) {
      const Packet bv = Eigen::internal::pset1<Packet>(alpha * bj[kIndexB ? ib[p] : p]);
      const double* ap = a + static_cast<long>(lda) * (kIndexA ? ia[p] : p);
      for (int i = 0; i < kPackets; ++i)
        acc[i] =
            Eigen::internal::pmadd(Eigen::internal::ploadu<Packet>(ap + i * kSize), bv, acc[i]);
    }
    for (int i = 0; i < kPackets; ++i) Eigen::internal::pstoreu(cj + i * kSize, acc[i]);
  }
}

template <bool kIndexA, bool kIndexB>
inline void AddProductAnyRows(int M, double* c, int ldc, const double* a, int lda, const int* ia,
                              const double* b, int ldb, const int* ib, int K, int n, double alpha) {
  for (int j = 0; j < n; ++j) {
    double* cj = c + static_cast<long>(ldc) * j;
    const double* bj = b + static_cast<long>(ldb) * j;
    for (int p = 0; p < K; ++p) {
      const double bv = alpha * bj[kIndexB ? ib[p] : p];
      const double* ap = a + static_cast<long>(lda) * (kIndexA ? ia[p] : p);
      for (int i = 0; i < M; ++i) cj[i] += ap[i] * bv;
    }
  }
}

// C(M × n) += α A(:, ia) B(ib, :) with K inner terms; ia / ib are read only with kIndexA /
// kIndexB.
template <bool kIndexA, bool kIndexB>
inline void AddProduct(int M, double* c, int ldc, const double* a, int lda, const int* ia,
                       const double* b, int ldb, const int* ib, int K, int n, double alpha = 1.0) {
  switch (M) {
    case 0:
      return;
    case 4:
      return AddProductFixed<4, kIndexA, kIndexB>(c, ldc, a, lda, ia, b, ldb, ib, K, n, alpha);
    case 8:
      return AddProductFixed<8, kIndexA, kIndexB>(c, ldc, a, lda, ia, b, ldb, ib, K, n, alpha);
    case 12:
      return AddProductFixed<12, kIndexA, kIndexB>(c, ldc, a, lda, ia, b, ldb, ib, K, n, alpha);
    case 16:
      return AddProductFixed<16, kIndexA, kIndexB>(c, ldc, a, lda, ia, b, ldb, ib, K, n, alpha);
    case 20:
      return AddProductFixed<20, kIndexA, kIndexB>(c, ldc, a, lda, ia, b, ldb, ib, K, n, alpha);
    default:
      return AddProductAnyRows<kIndexA, kIndexB>(M, c, ldc, a, lda, ia, b, ldb, ib, K, n, alpha);
  }
}

// The lower triangle of the symmetric M × M product C += α A(:, ia) B(ib, :) (B's M columns
// the same rows' transpose, e.g. Aᵀ P A): in blocks of 4 columns, block g from row g on, so
// ~5/8 of the full product's multiply-adds at M = 16 (4 + 8 + 12 + 16 rows of 16); entries
// above the blocks' diagonals are partly written (rows g..g+3 of block g) and must be
// overwritten by SymmetrizeFromLower before use.
template <bool kIndexA, bool kIndexB>
inline void AddSymmetricProductLower(int M, double* c, int ldc, const double* a, int lda,
                                     const int* ia, const double* b, int ldb, const int* ib, int K,
                                     double alpha = 1.0) {
  for (int g = 0; g < M; g += 4) {
    const int cols = M - g < 4 ? M - g : 4;
    AddProduct<kIndexA, kIndexB>(M - g, c + g + static_cast<long>(ldc) * g, ldc, a + g, lda, ia,
                                 b + static_cast<long>(ldb) * g, ldb, ib, K, cols, alpha);
  }
}

// C(i, j) = C(j, i) for i < j (the strict upper triangle from the lower); true when every
// entry of the lower triangle, so of the result, is finite (checked in the same pass: Σ c · 0
// is 0 exactly when no entry is ±∞ or NaN).
inline bool SymmetrizeFromLower(int M, double* c, int ldc) {
  double zero = 0;
  for (int j = 0; j < M; ++j) {
    const double* cj = c + static_cast<long>(ldc) * j;
    zero += cj[j] * 0.0;
    for (int i = 0; i < j; ++i) {
      const double v = c[j + static_cast<long>(ldc) * i];
      zero += v * 0.0;
      c[i + static_cast<long>(ldc) * j] = v;
    }
  }
  return zero == 0;
}

// y(j) += α Σ_i M(i, j) x(i) for j < n (Mᵀ x by dot products of M's m-row columns).
inline void AddTransposedProduct(int m, int n, const double* M, int ldm, const double* x, double* y,
                                 double alpha = 1.0) {
  for (int j = 0; j < n; ++j) {
    const double* mj = M + static_cast<long>(ldm) * j;
    double acc = 0;
    for (int i = 0; i < m; ++i) acc += mj[i] * x[i];
    y[j] += alpha * acc;
  }
}

// Cholesky factor L Lᵀ = H of the n × n symmetric H (its lower triangle read, column-major with
// leading dimension ld) into the lower triangle of L (the same layout; the strict upper
// triangle is not written) and the reciprocals of its diagonal into inv_diag (n entries: the
// triangular solves below multiply by them instead of dividing, a division's latency being
// ~4 multiply-adds' on the solves' dependency chains). False as soon as a pivot is not positive
// (or NaN). Left-looking, for the input block's size (nu ≤ ~8) where Eigen's blocked LLT's
// overhead dominates.
template <int N>
inline bool CholeskyFixed(const double* H, int ldh, double* L, int ldl, double* inv_diag) {
  for (int j = 0; j < N; ++j) {
    double* lj = L + static_cast<long>(ldl) * j;
    const double* hj = H + static_cast<long>(ldh) * j;
    double c[N];
    for (int i = j; i < N; ++i) c[i] = hj[i];
    for (int p = 0; p < j; ++p) {
      const double* lp = L + static_cast<long>(ldl) * p;
      const double f = lp[j];
      for (int i = j; i < N; ++i) c[i] -= lp[i] * f;
    }
    if (!(c[j] > 0)) return false;
    const double r = std::sqrt(c[j]);
    const double inv = 1.0 / r;
    lj[j] = r;
    inv_diag[j] = inv;
    for (int i = j + 1; i < N; ++i) lj[i] = c[i] * inv;
  }
  return true;
}

inline bool Cholesky(int n, const double* H, int ldh, double* L, int ldl, double* inv_diag) {
  if (n == 4) return CholeskyFixed<4>(H, ldh, L, ldl, inv_diag);
  for (int j = 0; j < n; ++j) {
    double* lj = L + static_cast<long>(ldl) * j;
    const double* hj = H + static_cast<long>(ldh) * j;
    for (int i = j; i < n; ++i) lj[i] = hj[i];
    for (int p = 0; p < j; ++p) {  // column j −= L(j:n, p) L(j, p)
      const double* lp = L + static_cast<long>(ldl) * p;
      const double f = lp[j];
      for (int i = j; i < n; ++i) lj[i] -= lp[i] * f;
    }
    const double d = lj[j];
    if (!(d > 0)) return false;
    const double r = std::sqrt(d);
    lj[j] = r;
    const double inv = 1.0 / r;
    inv_diag[j] = inv;
    for (int i = j + 1; i < n; ++i) lj[i] *= inv;
  }
  return true;
}

// X ← L⁻¹ X for m columns (n rows, leading dimension ldx), with a compile-time n (the loops
// unrolled, the columns' chains independent) or a run-time one.
template <int N>
inline void LowerSolveFixed(const double* L, int ldl, const double* inv_diag, double* X, int ldx,
                            int m) {
  for (int c = 0; c < m; ++c) {
    double* x = X + static_cast<long>(ldx) * c;
    double v[N];
    for (int i = 0; i < N; ++i) v[i] = x[i];
    for (int j = 0; j < N; ++j) {
      const double* lj = L + static_cast<long>(ldl) * j;
      v[j] *= inv_diag[j];
      for (int i = j + 1; i < N; ++i) v[i] -= lj[i] * v[j];
    }
    for (int i = 0; i < N; ++i) x[i] = v[i];
  }
}

inline void LowerSolveAny(int n, const double* L, int ldl, const double* inv_diag, double* X,
                          int ldx, int m) {
  for (int c = 0; c < m; ++c) {
    double* x = X + static_cast<long>(ldx) * c;
    for (int j = 0; j < n; ++j) {
      const double* lj = L + static_cast<long>(ldl) * j;
      const double v = x[j] * inv_diag[j];
      x[j] = v;
      for (int i = j + 1; i < n; ++i) x[i] -= lj[i] * v;
    }
  }
}

// X ← L⁻¹ X for the m columns of X (n rows, leading dimension ldx), L and inv_diag from
// Cholesky().
inline void LowerSolve(int n, const double* L, int ldl, const double* inv_diag, double* X,
                       int ldx, int m) {
  switch (n) {
    case 0:
      return;
    case 4:
      return LowerSolveFixed<4>(L, ldl, inv_diag, X, ldx, m);
    default:
      return LowerSolveAny(n, L, ldl, inv_diag, X, ldx, m);
  }
}

// x ← L⁻ᵀ x (one column of n entries), L and inv_diag from Cholesky().
template <int N>
inline void UpperSolveFixed(const double* L, int ldl, const double* inv_diag, double* x) {
  double v[N];
  for (int i = 0; i < N; ++i) v[i] = x[i];
  for (int j = N - 1; j >= 0; --j) {
    const double* lj = L + static_cast<long>(ldl) * j;
    double a = v[j];
    for (int i = j + 1; i < N; ++i) a -= lj[i] * v[i];
    v[j] = a * inv_diag[j];
  }
  for (int i = 0; i < N; ++i) x[i] = v[i];
}

inline void UpperSolve(int n, const double* L, int ldl, const double* inv_diag, double* x) {
  if (n == 4) return UpperSolveFixed<4>(L, ldl, inv_diag, x);
  for (int j = n - 1; j >= 0; --j) {
    const double* lj = L + static_cast<long>(ldl) * j;
    double v = x[j];
    for (int i = j + 1; i < n; ++i) v -= lj[i] * x[i];
    x[j] = v * inv_diag[j];
  }
}

}  // namespace stage_kernels
}  // namespace softmpc
