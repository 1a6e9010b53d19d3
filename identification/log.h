// Logged time series for identification, read from softmpc's own run CSV or from the SoPrA
// lab's formats (data/sopra/README.md), converted to SI units and our sign convention at the
// boundary.
//
// Every signal is a matrix with one row per kept sample (row k is time[k]):
//   q        N×nq   curvature (θx, θy) per section, rad           (size 0×0 if not logged)
//   dq       N×nq   curvature rates, rad/s                         (size 0×0 if not logged)
//   p_cmd    N×nc   commanded chamber pressures, Pa                (size 0×0 if not logged)
//   p_meas   N×nc   measured chamber pressures, Pa                 (size 0×0 if not logged)
//
// Rows with a NaN, an infinity or an empty field are skipped and reported in `skipped`
// (file line numbers) and in `warnings`; they are never used. A sample that follows skipped
// rows starts a new contiguous piece (ContiguousPieces), so that no fit integrates across the
// hole.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace softmpc {

/// A malformed log: names the file, the 1-based line and column (0 when the problem is not
/// tied to one) and what was expected.
class LogError : public std::runtime_error {
 public:
  LogError(std::string file, int line, int column, std::string why);
  const std::string& file() const { return file_; }
  int line() const { return line_; }
  int column() const { return column_; }
  const std::string& why() const { return why_; }

 private:
  std::string file_;
  int line_, column_;
  std::string why_;
};

enum class LogFormat {
  kAuto,         ///< decided from the header
  kSoftmpcRun,   ///< softmpc run CSV (experiments/run_log.h, `softmpc simulate`, `excite`):
                 ///< time_s, q<i>_rad, dq<i>_radps or dq<i>_rad_per_s, p_cmd<j>_Pa,
                 ///< p_meas<j>_Pa (or p<j>_Pa), found by name; other columns are not read
  kValveStep,    ///< lab valve log: time(sec), p_des[0..5], p_meas[0..5] (mbar)
  kLabMpc,       ///< lab MPC_logger: timestamp, x..err, q_0..q_3 (θx, −θy), p_0..p_5 (mbar, cmd)
};
const char* ToString(LogFormat format);

struct TimeSeriesLog {
  std::string source;            ///< file it came from
  LogFormat format = LogFormat::kAuto;
  Eigen::VectorXd time;          ///< s, strictly increasing
  Eigen::MatrixXd q, dq, p_cmd, p_meas;
  /// The logged tip position (N × 3, m; the lab's x, y, z, a softmpc run's tip_x_m, ...), where
  /// the log has it; 0 × 0 otherwise. The lab's is motion capture's, in their frame (= ours).
  Eigen::MatrixXd tip;
  std::vector<int> skipped;      ///< file lines (1-based) of rows skipped for NaN/missing values
  std::vector<int> piece_starts; ///< sample indices starting a contiguous piece (always has 0)
  std::vector<std::string> warnings;

  int size() const { return static_cast<int>(time.size()); }
  bool has_q() const { return q.rows() > 0; }
  bool has_dq() const { return dq.rows() > 0; }
  bool has_p_cmd() const { return p_cmd.rows() > 0; }
  bool has_p_meas() const { return p_meas.rows() > 0; }
  bool has_tip() const { return tip.rows() > 0; }
  int num_chambers() const {
    return static_cast<int>(has_p_meas() ? p_meas.cols() : p_cmd.cols());
  }
  /// [begin, end) sample ranges without skipped rows inside and, if max_gap_s > 0, without a
  /// sample interval longer than max_gap_s (a logger that dropped samples: what happened in
  /// between is unknown, so no fit integrates across it).
  std::vector<std::pair<int, int>> ContiguousPieces(double max_gap_s = 0) const;
};

struct LogReadOptions {
  LogFormat format = LogFormat::kAuto;
  /// Lab pressures are in mbar: multiply by this to get Pa.
  double lab_pressure_to_pa = 100.0;
  /// Lab MPC_logger q is (θx, −θy) per section: multiply odd entries by this.
  double lab_theta_y_sign = -1.0;
  /// A log with more than this fraction of its rows skipped is an error, not a warning.
  double max_skipped_fraction = 0.5;
  /// Physical bounds (SI, after unit conversion): a finite value beyond them is an error of the
  /// log (LogError with line and column), not data. identify sets max_abs_pressure_pa to
  /// 10 × the arm's p_max.
  double max_abs_pressure_pa = 1e7;    ///< |p| of p_cmd and p_meas
  double min_pressure_pa = -1.5e5;     ///< gauge pressure below vacuum is impossible
  double max_abs_curvature_rad = 20;   ///< |θx|, |θy| per section
  double max_abs_rate_radps = 1e4;     ///< |θ̇|
  double max_abs_time_s = 1e9;
  /// Sample intervals (after skipped rows are dropped): one below min_interval_s (a repeated
  /// timestamp, or time not in seconds) or below min_relative_interval × the log's median (a
  /// garbled timestamp) is an error of the log (LogError with the line), not data.
  double min_interval_s = 1e-6;
  double min_relative_interval = 1e-3;
  /// Called every progress_rows data rows with the rows read so far and the file line (a
  /// progress line for long files); empty: not called.
  std::function<void(long rows, long line)> progress;
  int progress_rows = 100000;
  /// The data rows expected (MeasureLog), to size the buffers once; 0: grown as read.
  long expected_rows = 0;
  bool IsValid(std::string* why) const;
};

/// At most this many skipped rows get a warning line each (TimeSeriesLog::warnings); the first
/// warning counts them all and `skipped` lists every one.
inline constexpr std::size_t kMaxRowWarnings = 20;

/// Reads one log. Throws LogError (file, line, column, expectation) on a missing file, a missing
/// header or required column, a row with the wrong number of fields, a field that is not a
/// number, a value outside the physical bounds of the options, time that does not increase,
/// degenerate sample intervals (min_interval_s, min_relative_interval), or fewer than two usable
/// rows. Cost: one pass over the file, linear in its size; memory about 8 bytes per value kept
/// (twice that while the last rows are converted).
TimeSeriesLog ReadLog(const std::filesystem::path& file, const LogReadOptions& options = {});

/// A log file's size, found without reading it into memory: its data rows (non-blank lines after
/// the header), the time from its first to its last data row (0 when either does not parse as a
/// number) and its bytes. One pass at disk speed, for the work limits before ReadLog. Throws
/// LogError on a missing file or a header ReadLog would refuse.
struct LogExtent {
  long rows = 0;
  double span_s = 0;
  std::uintmax_t bytes = 0;
};
LogExtent MeasureLog(const std::filesystem::path& file, const LogReadOptions& options = {});

/// Writes a log in the softmpc run CSV schema (the columns it has), readable by ReadLog.
void WriteRunLog(const TimeSeriesLog& log, const std::filesystem::path& file);

}  // namespace softmpc
