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

/// The fast part of an error trace (time, |tip − ref|): the RMS of its content between lo_hz and
/// hi_hz over [t0, t1], the trace resampled linearly at fs_hz, its mean removed, a Hann window
/// (the RMS of a sinusoid of amplitude a in the band is a/√2; of a constant, or of a sinusoid
/// well outside the band, about 0). What the real arm's 2 Hz motion puts into the error and a
/// smooth replay lacks. NaN on fewer than 8 samples.
double BandRms(const std::vector<std::pair<double, double>>& trace, double t0, double t1,
               double lo_hz, double hi_hz, double fs_hz = 15);
/// Reads a lab MPC_logger file (columns timestamp, x, y, z, x_ref, y_ref, z_ref, p_0…p_5, as the
/// recorded references read them: errors name the file, line and column).
RealRun LoadRealRun(const std::string& file, double skip_s);

/// One replay scenario × plant: the real run beside the plant's runs over seeds.
struct SimToRealRow {
  std::string scenario, plant;
  RealRun real;
  std::vector<double> rmse_m;  ///< per seed, the runs' metrics (after skip_s)
  double median_rmse_m = 0;
  /// The fast part (BandRms in [band_lo_hz, band_hi_hz], after skip_s and within the runs' time)
  /// of the real run's error and, per seed, of the runs' errors; their median.
  double band_lo_hz = 0, band_hi_hz = 0;
  double real_fast_m = 0;
  std::vector<double> fast_m;
  double median_fast_m = 0;
  /// Share of the real run's samples (after skip_s, within the runs' time) whose error lies within
  /// [min, max] of the seeds' errors at that time (NaN with fewer than two seeds).
  double inside_fraction = 0;
  int samples = 0;
};
/// The rows of every scenario started from a log, per plant (runs of other scenarios ignored);
/// the fast parts in the band [band_lo_hz, band_hi_hz].
std::vector<SimToRealRow> SimToRealRows(const std::vector<RunRecord>& runs,
                                        double band_lo_hz, double band_hi_hz);

/// Per plant (in the order first seen), the geometric mean over its logs of the fast-part ratio
/// median_fast_m / real_fast_m (NaN where a ratio is not finite and positive): how far the plant's
/// replays swing from the real runs' over a set of logs, 1 a match.
std::vector<std::pair<std::string, double>> FastRatioGeometricMeans(
    const std::vector<SimToRealRow>& rows);

/// Markdown: per scenario and plant, the real RMS, the seeds' median [min, max], the ratio, the
/// share inside the spread, and the fast parts (real, the seeds' median, their ratio).
std::string FormatSimToReal(const std::vector<SimToRealRow>& rows);

/// Per replay scenario, three plots next to the figure's others (dir/plots): the error over time
/// (the real run and every run), the tip path in the horizontal plane (the reference, the real
/// run, every run) and the commanded chamber pressures (the real run and the first seed of each
/// plant); PNG, and the data as CSV. False with why when gnuplot fails.
bool WriteSimToRealPlots(const std::filesystem::path& dir, const std::vector<RunRecord>& runs,
                         const std::string& gnuplot, std::string* why);

}  // namespace softmpc
