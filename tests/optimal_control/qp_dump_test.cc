// QP dumps (optimal_control/qp_dump.h): the writer/reader round trip is exact bit for bit; a
// corrupted or truncated file is refused naming the file and the record; and the shipped dumps
// (benchmarks/data/qp_*.dump) re-solve from their recorded starting points to their recorded
// results (the solver is deterministic: objective 1e-9 relative, primal 1e-6), except a QP
// recorded unpolished, which must lie between the record and the exact optimum.
#include "optimal_control/qp_dump.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>

#include "optimal_control/condensed_qp.h"


namespace softmpc {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

Eigen::MatrixXd Normal(std::mt19937& gen, int r, int c) {
  std::normal_distribution<> n;
  Eigen::MatrixXd m(r, c);
  for (int i = 0; i < r * c; ++i) m.data()[i] = n(gen);
  return m;
}

// A random convex stage-wise QP of varying stage sizes with every kind of block the encoder
// distinguishes: zero, constant (±∞ bounds), equal to the previous stage's, sparse, dense,
// fixed components (lo = hi), soft rows, a −0.0.
StageQp RandomQp(unsigned seed, int N) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<> u01(0, 1);
  std::vector<int> nx(N + 1), nu(N + 1), ng(N + 1);
  for (int k = 0; k <= N; ++k) {
    nx[k] = k == 0 ? 3 : 5;
    nu[k] = k == N ? 0 : 2;
    ng[k] = k % 3;
  }
  StageQp qp;
  qp.Resize(nx, nu, ng);
  const Eigen::MatrixXd A = Normal(gen, 5, 5) * 0.3 + Eigen::MatrixXd::Identity(5, 5) * 0.5;
  for (int k = 0; k <= N; ++k) {
    if (k < N) {
      qp.A[k] = k == 0 ? Eigen::MatrixXd(Normal(gen, 5, 3)) : A;  // repeated from k = 2 on
      qp.B[k] = Normal(gen, 5, 2);
      qp.B[k](0, 0) = 0;  // sparse-ish
      if (k % 2) qp.b[k] = Normal(gen, 5, 1) * 0.1;
    }
    const int n = nx[k] + nu[k];
    const Eigen::MatrixXd M = Normal(gen, n, n);
    Eigen::MatrixXd H = 0.3 * M * M.transpose() / n;
    H.diagonal().array() += 0.2;
    qp.Q[k] = H.topLeftCorner(nx[k], nx[k]);
    qp.S[k] = H.bottomLeftCorner(nu[k], nx[k]);
    qp.R[k] = H.bottomRightCorner(nu[k], nu[k]);
    qp.q[k] = Normal(gen, nx[k], 1);
    qp.q[k][0] = -0.0;
    if (nu[k]) qp.r[k].setConstant(0.25);
    qp.C[k] = Normal(gen, ng[k], nx[k]);
    qp.D[k] = Normal(gen, ng[k], nu[k]);
    for (int i = 1; i < nx[k]; i += 2) qp.x_lo[k][i] = -u01(gen) - 0.5, qp.x_hi[k][i] = 1.0;
    for (int i = 0; i < nu[k]; ++i) qp.u_lo[k][i] = -0.5, qp.u_hi[k][i] = 0.5;
    for (int j = 0; j < ng[k]; ++j) {
      qp.g_hi[k][j] = u01(gen);
      if (j == 1) qp.soft_quadratic[k][j] = 5.0, qp.soft_linear[k][j] = 0.1;
    }
  }
  qp.x_lo[0] = qp.x_hi[0] = Normal(gen, 3, 1) * 0.1;  // x_0 fixed
  return qp;
}

template <typename M>
bool BitEqual(const std::vector<M>& a, const std::vector<M>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t k = 0; k < a.size(); ++k) {
    if (a[k].rows() != b[k].rows() || a[k].cols() != b[k].cols()) return false;
    if (a[k].size() && std::memcmp(a[k].data(), b[k].data(), sizeof(double) * a[k].size()) != 0)
      return false;
  }
  return true;
}

bool BitEqual(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void ExpectSameQp(const StageQp& a, const StageQp& b) {
  EXPECT_EQ(a.horizon, b.horizon);
  EXPECT_EQ(a.nx, b.nx);
  EXPECT_EQ(a.nu, b.nu);
  EXPECT_EQ(a.ng, b.ng);
  EXPECT_TRUE(BitEqual(a.A, b.A));
  EXPECT_TRUE(BitEqual(a.B, b.B));
  EXPECT_TRUE(BitEqual(a.b, b.b));
  EXPECT_TRUE(BitEqual(a.Q, b.Q));
  EXPECT_TRUE(BitEqual(a.R, b.R));
  EXPECT_TRUE(BitEqual(a.S, b.S));
  EXPECT_TRUE(BitEqual(a.q, b.q));
  EXPECT_TRUE(BitEqual(a.r, b.r));
  EXPECT_TRUE(BitEqual(a.x_lo, b.x_lo));
  EXPECT_TRUE(BitEqual(a.x_hi, b.x_hi));
  EXPECT_TRUE(BitEqual(a.u_lo, b.u_lo));
  EXPECT_TRUE(BitEqual(a.u_hi, b.u_hi));
  EXPECT_TRUE(BitEqual(a.C, b.C));
  EXPECT_TRUE(BitEqual(a.D, b.D));
  EXPECT_TRUE(BitEqual(a.g_lo, b.g_lo));
  EXPECT_TRUE(BitEqual(a.g_hi, b.g_hi));
  EXPECT_TRUE(BitEqual(a.soft_quadratic, b.soft_quadratic));
  EXPECT_TRUE(BitEqual(a.soft_linear, b.soft_linear));
}

std::string TempPath(const std::string& name) {
  return (std::filesystem::path(::testing::TempDir()) / name).string();
}

// Writes `count` solved random QPs (starts random) and returns what was written.
std::vector<QpRecord> WriteRandomDump(const std::string& path, int count) {
  RiccatiQpOptions options;
  options.tolerance = 1e-10;
  QpDumpWriter w(path, options, "random QPs");
  RiccatiQpSolver solver(options);
  std::vector<QpRecord> written;
  std::mt19937 gen(7);
  for (int i = 0; i < count; ++i) {
    QpRecord r;
    r.qp = RandomQp(100 + i, 4 + i % 3);
    RiccatiQpSolution s;
    solver.Setup(r.qp, &s);
    for (int k = 0; k <= r.qp.horizon; ++k) {
      s.x[k] = Normal(gen, r.qp.nx[k], 1) * 0.01;
      s.u[k] = Normal(gen, r.qp.nu[k], 1) * 0.01;
    }
    r.start_x = s.x, r.start_u = s.u;
    w.SetStart(s);
    solver.Solve(r.qp, &s);
    w.Write(r.qp, s);
    r.index = i;
    r.status = s.status, r.iterations = s.iterations, r.objective = s.objective;
    r.polished = s.polished;
    r.res_stationarity = s.res_stationarity, r.res_equality = s.res_equality;
    r.res_inequality = s.res_inequality, r.mu = s.mu;
    r.x = s.x, r.u = s.u;
    written.push_back(std::move(r));
  }
  w.Close();
  return written;
}

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc).write(bytes.data(), bytes.size());
}

std::string ReadError(const std::string& path) {
  try {
    ReadQpDump(path);
  } catch (const QpDumpError& e) {
    return e.what();
  }
  return "";
}

TEST(QpDumpTest, RoundTripIsExact) {
  const std::string path = TempPath("round_trip.dump");
  const std::vector<QpRecord> written = WriteRandomDump(path, 5);
  const QpDump dump = ReadQpDump(path);
  EXPECT_EQ(dump.version, 1);
  EXPECT_EQ(dump.description, "random QPs");
  EXPECT_EQ(dump.options.max_iterations, RiccatiQpOptions{}.max_iterations);
  EXPECT_TRUE(BitEqual(dump.options.tolerance, 1e-10));
  EXPECT_TRUE(BitEqual(dump.options.regularization, RiccatiQpOptions{}.regularization));
  EXPECT_TRUE(BitEqual(dump.options.acceptable_tolerance, RiccatiQpOptions{}.acceptable_tolerance));
  EXPECT_EQ(dump.options.warm_start, RiccatiQpOptions{}.warm_start);
  EXPECT_EQ(dump.options.polish, RiccatiQpOptions{}.polish);
  ASSERT_EQ(dump.records.size(), written.size());
  for (std::size_t i = 0; i < written.size(); ++i) {
    SCOPED_TRACE(i);
    const QpRecord &a = written[i], &b = dump.records[i];
    EXPECT_EQ(b.index, a.index);
    ExpectSameQp(a.qp, b.qp);
    EXPECT_TRUE(BitEqual(a.start_x, b.start_x));
    EXPECT_TRUE(BitEqual(a.start_u, b.start_u));
    EXPECT_EQ(b.status, a.status);
    EXPECT_EQ(b.iterations, a.iterations);
    EXPECT_TRUE(BitEqual(b.objective, a.objective));
    EXPECT_EQ(b.polished, a.polished);
    EXPECT_TRUE(BitEqual(b.res_stationarity, a.res_stationarity));
    EXPECT_TRUE(BitEqual(b.res_equality, a.res_equality));
    EXPECT_TRUE(BitEqual(b.res_inequality, a.res_inequality));
    EXPECT_TRUE(BitEqual(b.mu, a.mu));
    EXPECT_TRUE(BitEqual(b.x, a.x));
    EXPECT_TRUE(BitEqual(b.u, a.u));
  }
  // -0.0 and ±∞ survive.
  EXPECT_TRUE(std::signbit(dump.records[0].qp.q[0][0]));
  EXPECT_EQ(dump.records[0].qp.x_lo[1][0], -kInf);
  // A subsampled copy keeps the records' run indices, and is itself exact.
  const std::string every2 = TempPath("every2.dump");
  WriteQpDump(every2, dump, 2, "every 2nd");
  const QpDump sub = ReadQpDump(every2);
  ASSERT_EQ(sub.records.size(), 3u);
  EXPECT_EQ(sub.records[1].index, 2);
  ExpectSameQp(sub.records[2].qp, written[4].qp);
  EXPECT_TRUE(BitEqual(sub.records[2].x, written[4].x));
}

TEST(QpDumpTest, ReplayReproducesTheRecordedResults) {
  const std::string path = TempPath("replay.dump");
  WriteRandomDump(path, 4);
  const QpDump dump = ReadQpDump(path);
  RiccatiQpSolver solver(dump.options);
  RiccatiQpSolution s;
  for (const QpRecord& r : dump.records) {
    EXPECT_EQ(r.status, QpStatus::kSolved);
    ReplayQp(r, &solver, &s);
    const QpAgreement a = CompareQp(r, s);
    EXPECT_TRUE(a.status_equal);
    EXPECT_LE(a.objective_rel, 1e-9);
    EXPECT_LE(a.primal_abs, 1e-6);
    EXPECT_EQ(s.iterations, r.iterations);
  }
}

TEST(QpDumpTest, CorruptedOrTruncatedFilesAreRefusedNamingFileAndRecord) {
  const std::string path = TempPath("good.dump");
  WriteRandomDump(path, 4);
  const std::string bytes = ReadBytes(path);
  // Record boundaries: header, then "QREC", u32 length, payload, u64 checksum.
  std::vector<std::size_t> starts;
  std::size_t pos = bytes.find("QREC");
  while (pos != std::string::npos && starts.size() < 4) {
    starts.push_back(pos);
    std::uint32_t n;
    std::memcpy(&n, bytes.data() + pos + 4, 4);  // little-endian hosts (the test's)
    pos += 8 + n + 8;
  }
  ASSERT_EQ(starts.size(), 4u);
  const std::string bad = TempPath("bad.dump");

  WriteBytes(bad, bytes.substr(0, starts[2] + 100));  // inside record 2
  std::string why = ReadError(bad);
  EXPECT_THAT(why, ::testing::HasSubstr(bad));
  EXPECT_THAT(why, ::testing::HasSubstr("record 2"));
  EXPECT_THAT(why, ::testing::HasSubstr("run index 1"));
  EXPECT_THAT(why, ::testing::HasSubstr("truncated"));

  WriteBytes(bad, bytes.substr(0, bytes.size() - 8));  // the footer lost
  why = ReadError(bad);
  EXPECT_THAT(why, ::testing::HasSubstr("record 4"));
  EXPECT_THAT(why, ::testing::HasSubstr("no footer"));

  std::string flipped = bytes;
  flipped[starts[1] + 40] ^= 0x10;  // a bit of record 1's payload
  WriteBytes(bad, flipped);
  why = ReadError(bad);
  EXPECT_THAT(why, ::testing::HasSubstr(bad));
  EXPECT_THAT(why, ::testing::HasSubstr("record 1"));
  EXPECT_THAT(why, ::testing::HasSubstr("checksum"));

  std::string wrong_tag = bytes;
  wrong_tag[starts[3]] = 'X';
  WriteBytes(bad, wrong_tag);
  EXPECT_THAT(ReadError(bad), ::testing::HasSubstr("record 3"));

  std::string version = bytes;
  version[8] = 9;
  WriteBytes(bad, version);
  EXPECT_THAT(ReadError(bad), ::testing::HasSubstr("version 9"));

  WriteBytes(bad, "not a dump at all");
  EXPECT_THAT(ReadError(bad), ::testing::HasSubstr("not a QP dump"));
  EXPECT_THAT(ReadError(TempPath("missing.dump")), ::testing::HasSubstr("cannot open"));
  EXPECT_THROW(QpDumpWriter("/nonexistent-softmpc-dir/x.dump", RiccatiQpOptions{}),
               std::runtime_error);
}

// The agreement test of the shipped benchmark data: every QP re-solves to its recorded result.
class ShippedDumpTest : public ::testing::TestWithParam<const char*> {};

TEST_P(ShippedDumpTest, EveryQpReSolvesToItsRecordedResult) {
  const std::string path =
      std::string(SOFTMPC_SOURCE_DIR "/benchmarks/data/qp_") + GetParam() + ".dump";
  const QpDump dump = ReadQpDump(path);
  ASSERT_FALSE(dump.records.empty());
  EXPECT_FALSE(dump.description.empty());
  RiccatiQpSolver solver(dump.options);
  RiccatiQpSolution s;
  int mismatches = 0;
  double worst_objective = 0, worst_primal = 0;
  int unpolished = 0;
  for (const QpRecord& r : dump.records) {
    ReplayQp(r, &solver, &s);
    const QpAgreement a = CompareQp(r, s);
    if (!r.polished && r.status == QpStatus::kSolved) {
      // The recorded point is the interior point's last iterate (its polish was rejected), up
      // to ~1e-7 above the optimum (circle QP 0: 9.6e-8 above the condensed solver's): a
      // different initial point (RiccatiQpOptions::warm_initial_point) ends elsewhere in that
      // band, so ours must be solved, no worse than the record and no better than the exact
      // optimum (the condensed active-set solver's, itself checked against the dense KKT
      // solve in condensed_qp_test), rather than equal to the record.
      ++unpolished;
      EXPECT_EQ(s.status, QpStatus::kSolved) << "QP " << r.index;
      const double scale = 1e-12 * std::max(1.0, std::abs(r.objective));
      EXPECT_LE(s.objective, r.objective + scale) << "QP " << r.index;
      CondensedQpSolver exact;
      RiccatiQpSolution e;
      ASSERT_EQ(exact.Solve(r.qp, &e), QpStatus::kSolved) << "QP " << r.index;
      EXPECT_GE(s.objective, e.objective - scale) << "QP " << r.index;
      double primal = 0;
      for (int k = 0; k <= r.qp.horizon; ++k)
        primal = std::max({primal, (s.x[k] - e.x[k]).lpNorm<Eigen::Infinity>(),
                           (s.u[k] - e.u[k]).lpNorm<Eigen::Infinity>(),
                           (r.x[k] - e.x[k]).lpNorm<Eigen::Infinity>()});
      std::printf("QP %lld unpolished: objective %.3e above the exact optimum (record %.3e), "
                  "primal ours/record against it up to %.2e\n", static_cast<long long>(r.index),
                  s.objective - e.objective, r.objective - e.objective, primal);
      EXPECT_LT(s.res_inequality, 1e-9) << "QP " << r.index;
      continue;
    }
    mismatches += !a.status_equal;
    worst_objective = std::max(worst_objective, a.objective_rel);
    worst_primal = std::max(worst_primal, a.primal_abs);
    EXPECT_TRUE(a.status_equal) << "QP " << r.index << ": " << ToString(s.status) << " against "
                                << ToString(r.status);
    EXPECT_LE(a.objective_rel, 1e-9) << "QP " << r.index;
    EXPECT_LE(a.primal_abs, 1e-6) << "QP " << r.index;
  }
  RecordProperty("qps", static_cast<int>(dump.records.size()));
  std::printf("%s: %zu QPs (%d unpolished), status mismatches %d, objective rel %.2e, "
              "primal %.2e\n", GetParam(), dump.records.size(), unpolished, mismatches, worst_objective,
              worst_primal);
}

INSTANTIATE_TEST_SUITE_P(Shipped, ShippedDumpTest,
                         ::testing::Values("robust_n7_circle", "robust_n7_square",
                                           "pressure_n50_circle"));

}  // namespace
}  // namespace softmpc
