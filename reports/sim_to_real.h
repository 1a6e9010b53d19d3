// The figure sim_to_real (reports/paper.h): the lab's real closed-loop runs beside their replays
// on the twin. A replay scenario starts from a real log (initial: {from_log}) and tracks its
// recorded reference; the real run is that log: its tip (x, y, z, from the lab's kinematics of
// the measured q), its reference and its commanded pressures (mbar → Pa).
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "reports/report.h"

namespace softmpc {

/// A lab MPC_logger run: times (s), tip and reference (m), commanded pressures (Pa, N × 6).
struct RealRun {
  std::string file;
  std::vector<double> time_s;
  std::vector<Eigen::Vector3d> tip_m, ref_m;
  Eigen::MatrixXd p_cmd_pa;
  /// RMS of |tip − ref| over the samples at or after skip_s.
  double rmse_m = 0;
};
/// Reads a lab MPC_logger file (columns timestamp, x, y, z, x_ref, y_ref, z_ref, p_0…p_5, as the
/// recorded references read them: errors name the file, line and column).
RealRun LoadRealRun(const std::string& file, double skip_s);

/// One replay scenario × plant: the real run beside the plant's runs over seeds.
struct SimToRealRow {
  std::string scenario, plant;
  RealRun real;
  std::vector<double> rmse_m;  ///< per seed, the runs' metrics (after skip_s)
  double median_rmse_m = 0;
  /// Share of the real run's samples (after skip_s, within the runs' time) whose error lies within
  /// [min, max] of the seeds' errors at that time (NaN with fewer than two seeds).
  double inside_fraction = 0;
  int samples = 0;
};
/// The rows of every scenario started from a log, per plant (runs of other scenarios ignored).
std::vector<SimToRealRow> SimToRealRows(const std::vector<RunRecord>& runs);

/// Markdown: per scenario and plant, the real RMS, the seeds' median [min, max], the ratio and the
/// share inside the spread.
std::string FormatSimToReal(const std::vector<SimToRealRow>& rows);

/// Per replay scenario, three plots next to the figure's others (dir/plots): the error over time
/// (the real run and every run), the tip path in the horizontal plane (the reference, the real
/// run, every run) and the commanded chamber pressures (the real run and the first seed of each
/// plant); PNG, and the data as CSV. False with why when gnuplot fails.
bool WriteSimToRealPlots(const std::filesystem::path& dir, const std::vector<RunRecord>& runs,
                         const std::string& gnuplot, std::string* why);

}  // namespace softmpc
