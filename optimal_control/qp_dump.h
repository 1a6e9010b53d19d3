// QP dumps: the stage-wise QPs (riccati_qp.h) a closed-loop run solves, each with the solver's
// starting point and its result, written to a versioned binary file and read back, so that a
// solver change can be measured and checked on exactly the problems the MPC poses
// (benchmarks/optimal_control/qp_benchmark.cc, tests/optimal_control/qp_dump_test.cc). The
// format is specified in docs/solver.md ("QP dumps"); in short:
//
//   header  "SMQPDUMP", u32 version (1), the RiccatiQpOptions the QPs were solved with, a
//           free-text description
//   record  "QREC", u32 payload bytes, payload, u64 FNV-1a of the payload   (one per QP)
//   footer  "QEND", u32 number of records
//
// Every number little-endian, doubles IEEE-754 binary64 bit for bit (the round trip is exact).
// Each block of a payload (a matrix or vector of the QP, the start or the result) is stored
// zero, constant, equal to the previous stage's, sparse or dense, whichever is smallest.
//
// The SQP back-end writes one when SqpOptions::dump_qps_file is set (MPC key
// solver.dump_qps_file); off, its cost is one pointer check per QP.
#pragma once

#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "optimal_control/riccati_qp.h"

namespace softmpc {

/// A dump that cannot be read: the message names the file and the record (QP) at fault.
class QpDumpError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One QP of a dump.
struct QpRecord {
  std::int64_t index = 0;  ///< its position in the run that wrote it (0-based; kept by Subsample)
  StageQp qp;              ///< the problem exactly as the solver received it
  /// The solver's starting point: RiccatiQpSolution::x, u on entry to Solve (used when the
  /// options' warm_start is on).
  std::vector<Eigen::VectorXd> start_x, start_u;
  // The recorded result.
  QpStatus status = QpStatus::kNumericalFailure;
  int iterations = 0;
  double objective = 0;
  bool polished = false;
  double res_stationarity = 0, res_equality = 0, res_inequality = 0, mu = 0;
  std::vector<Eigen::VectorXd> x, u;
};

struct QpDump {
  int version = 0;
  RiccatiQpOptions options;  ///< the options every QP of the file was solved with
  std::string description;
  std::vector<QpRecord> records;
};

class QpDumpWriter {
 public:
  /// Opens (truncates) path and writes the header; throws std::runtime_error naming the path if
  /// it cannot be opened.
  QpDumpWriter(const std::string& path, const RiccatiQpOptions& options,
               const std::string& description = "");
  ~QpDumpWriter();  ///< Close()
  QpDumpWriter(const QpDumpWriter&) = delete;
  QpDumpWriter& operator=(const QpDumpWriter&) = delete;

  /// Keeps a copy of the starting point (the solution's x, u before Solve).
  void SetStart(const RiccatiQpSolution& start);
  /// Appends a record: qp, the start of SetStart, the result. Runs the index on by one.
  void Write(const StageQp& qp, const RiccatiQpSolution& result);
  /// Appends a record as it is (its own index).
  void Write(const QpRecord& record);
  /// Writes the footer and closes the file (later Writes throw). Idempotent.
  void Close();

  const std::string& path() const { return path_; }
  std::int64_t records() const { return count_; }

 private:
  void WriteRecord(std::int64_t index, const StageQp& qp, const std::vector<Eigen::VectorXd>& sx,
                   const std::vector<Eigen::VectorXd>& su, QpStatus status, int iterations,
                   double objective, bool polished, const double residuals[4],
                   const std::vector<Eigen::VectorXd>& x, const std::vector<Eigen::VectorXd>& u);
  std::string path_;
  std::FILE* file_ = nullptr;
  std::int64_t next_index_ = 0, count_ = 0;
  std::vector<Eigen::VectorXd> start_x_, start_u_;
  std::string buffer_;
};

/// Reads a whole dump; throws QpDumpError naming path and the record at fault (bad magic or
/// version, truncation, a checksum mismatch, inconsistent sizes, a missing footer).
QpDump ReadQpDump(const std::string& path);

/// Writes every stride-th record of `dump` (records 0, stride, 2·stride, …) to path, with the
/// dump's options and the given description.
void WriteQpDump(const std::string& path, const QpDump& dump, int stride = 1,
                 const std::string& description = "");

/// Re-solves record from its recorded starting point with `solver` (whose options should be the
/// dump's); `solution` is the solver's output (sized on first use).
QpStatus ReplayQp(const QpRecord& record, RiccatiQpSolver* solver, RiccatiQpSolution* solution);

/// Agreement of a re-solve with the recorded result.
struct QpAgreement {
  /// |f − f_rec| / max(1, |f_rec|) (the step QPs' objectives are O(1) or smaller).
  double objective_rel = 0;
  double primal_abs = 0;  ///< max |x − x_rec|, |u − u_rec| over every stage and entry
  bool status_equal = true;
};
QpAgreement CompareQp(const QpRecord& record, const RiccatiQpSolution& solution);

}  // namespace softmpc
