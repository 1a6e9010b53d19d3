// `softmpc identify`: fit valve dynamics (--fit pressure) or arm dynamics (--fit dynamics) to
// logs, write the identified arm YAML and print a report (parameters with std devs, fit RMSE,
// held-out prediction error of identified vs nominal); or fit the twin plant's parts (--fit twin:
// valve response, measurement, disturbance; identification/twin_fit.h) and write its YAML.
#include <fcntl.h>
#include <fmt/core.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <fmt/ranges.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "app/command_registry.h"
#include "app/work_limits_option.h"
#include "identification/arm_fit.h"
#include "identification/koopman_fit.h"
#include "identification/log.h"
#include "identification/pressure_fit.h"
#include "identification/residual_fit.h"
#include "identification/simulation.h"
#include "identification/twin_fit.h"
#include "model/arm_model.h"
#include "model/residual_model.h"
#include "common/config_file.h"
#include <yaml-cpp/yaml.h>

namespace softmpc::app {
namespace {

std::string Join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : " ") + x;
  return s;
}

struct IdentifyArgs {
  std::string arm = "config/arms/sopra.yaml";
  std::vector<std::string> logs, validate;
  std::string fit;
  std::string out;
  std::string holdout = "none";
  std::string valve_log;
  double twin_damping_scale = 0;
  std::string twin_q_noise = "tip";   ///< --q-noise: tip or smoothing
  bool directions = false;
  bool fix_stiffness = false, fix_damping = false, fix_actuation = false;
  bool allow_large = false, quiet = false;
  double progress_s = 10;  ///< --progress: seconds between progress lines (0: every event)
  ArmFitOptions arm_fit;
  PressureFitOptions pressure_fit;
  PredictionOptions prediction;
  std::string residual_options = "config/identification/residual.yaml";
  std::string koopman_options = "config/identification/koopman.yaml";
  std::string baseline_arm;
  std::vector<double> horizons;
  std::string select;  ///< residual, koopman: none | cv; empty: the options file's selection.method
};

// Progress lines on stderr ("softmpc identify: ... (elapsed 0:42)"), at most one per
// --progress seconds (0: every event; --quiet: none). Long reads and fits say where they are.
class Progress {
 public:
  Progress(double interval_s, bool quiet)
      : interval_s_(interval_s), quiet_(quiet), start_(std::chrono::steady_clock::now()),
        last_(start_) {}
  void operator()(const std::string& what) {
    if (quiet_) return;
    const auto now = std::chrono::steady_clock::now();
    if (interval_s_ > 0 && std::chrono::duration<double>(now - last_).count() < interval_s_)
      return;
    last_ = now;
    const long s = std::lround(std::chrono::duration<double>(now - start_).count());
    fmt::print(stderr, "softmpc identify: {} (elapsed {}:{:02})\n", what, s / 60, s % 60);
  }
  /// As a callback for the libraries' options.
  std::function<void(const std::string&)> Callback() {
    return [this](const std::string& what) { (*this)(what); };
  }
  bool quiet() const { return quiet_; }
  /// The rows of each input file, as counted before reading (to size the buffers).
  std::map<std::string, long> rows;
  long RowsOf(const std::string& file) const {
    const auto it = rows.find(file);
    return it == rows.end() ? 0 : it->second;
  }

 private:
  double interval_s_;
  bool quiet_;
  std::chrono::steady_clock::time_point start_, last_;
};

// Logged pressures beyond 10 × the arm's p_max are errors of the log, not data.
std::vector<TimeSeriesLog> ReadLogs(const std::vector<std::string>& files, const ArmParams& arm,
                                    Progress& progress) {
  LogReadOptions options;
  options.max_abs_pressure_pa = 10 * arm.p_max_pa;
  std::vector<TimeSeriesLog> logs;
  for (const auto& f : files) {
    options.expected_rows = progress.RowsOf(f);
    options.progress = [&](long rows, long) {
      progress(fmt::format("reading {}: {} rows", f, rows));
    };
    logs.push_back(ReadLog(f, options));
    for (const auto& w : logs.back().warnings) fmt::print(stderr, "warning: {}\n", w);
  }
  return logs;
}

// Every input file's size (rows, logged time) before any is read, against the work limits of
// config/limits.yaml: a log beyond them is refused before any work, with the estimate and
// --allow-large. The estimate is printed when the work is long (a progress line).
void CheckInputs(const IdentifyArgs& args, Progress& progress) {
  const WorkLimits limits = LoadAppWorkLimits(args.allow_large);
  std::vector<std::string> files = args.logs;
  files.insert(files.end(), args.validate.begin(), args.validate.end());
  if (!args.valve_log.empty()) files.push_back(args.valve_log);
  long rows = 0;
  double span = 0, seconds = 0, memory = 0;
  for (const auto& f : files) {
    const LogExtent e = MeasureLog(f);
    progress.rows[f] = e.rows;
    // The twin's valve log is a valve fit's input.
    const std::string fit = f == args.valve_log ? "pressure" : args.fit;
    double s = e.rows * CostOf(limits.log_row_cost_s, fit) +
               e.span_s * CostOf(limits.log_second_cost_s, fit);
    // The solves' share scales with the iterations they may take (the costs are for 100).
    if (fit != "pressure") s *= 0.5 + 0.5 * std::min(1.0, args.arm_fit.max_iterations / 100.0);
    rows += e.rows;
    span += e.span_s;
    seconds += s;
    memory += e.rows * CostOf(limits.log_row_bytes, fit);
  }
  const WorkEstimate e = CheckInputWork(
      "identify", fmt::format("the {} rows ({:.0f} s of log) of {}", rows, span, Join(files)),
      rows, limits.max_log_rows, "max_log_rows", seconds, memory, limits);
  if (!progress.quiet() && (seconds > 10 || !e.exceeded.empty()))
    fmt::print(stderr,
               "softmpc identify: {} rows ({:.0f} s of log) in {} file(s): about {} of compute "
               "and {} of memory{}\n",
               rows, span, files.size(), HumanSeconds(seconds), HumanBytes(memory),
               e.exceeded.empty() ? ""
                                  : " (beyond the work limits: " + e.exceeded + "; --allow-large)");
}

// A --validate log that is also a --log would validate on the training data.
void RefuseTrainingLogsAsValidation(const std::vector<std::string>& logs,
                                    const std::vector<std::string>& validate) {
  namespace fs = std::filesystem;
  for (const auto& v : validate)
    for (const auto& l : logs) {
      std::error_code ec;
      if (v == l || fs::equivalent(v, l, ec))
        throw UsageError(
            "identify: --validate " + v +
            " is also a --log: validation on the training data is not held out (use --holdout "
            "last-step to validate on a held-out part of the training logs)");
    }
}

// Before any fit (a fit takes minutes): the --out file can be written where it is named.
void CheckOutput(const std::string& out) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(out).parent_path();
  std::error_code ec;
  if (!dir.empty() && !fs::is_directory(dir, ec))
    throw UsageError(
        fmt::format("identify: --out {}: the directory {} does not exist", out, dir.string()));
  if (fs::is_directory(out, ec))
    throw UsageError(fmt::format("identify: --out {} is a directory", out));
  // Can the file be created there (a name too long, a read-only or special file system)? Try
  // it, and remove what the try created.
  const int fd = ::open(out.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd >= 0) {
    ::close(fd);
    ::unlink(out.c_str());
  } else if (errno == EEXIST) {
    if (!fs::is_regular_file(out, ec) || ::access(out.c_str(), W_OK) != 0)
      throw UsageError(fmt::format("identify: --out {}: cannot replace it: {}", out,
                                              fs::is_regular_file(out, ec)
                                                  ? std::strerror(errno)
                                                  : "it is not a regular file"));
  } else {
    throw UsageError(
        fmt::format("identify: --out {}: cannot write there: {}", out, std::strerror(errno)));
  }
}

// Before any fit: the arm fits need every log to carry the arm's q and chambers and (for the
// training logs) at least one piece between gaps long enough to smooth and cut into windows;
// the messages name the file and the flag (the library names its option fields).
void CheckArmLogs(const std::vector<TimeSeriesLog>& logs, const char* flag, const ArmParams& arm,
                  const ArmFitOptions& o, bool need_pieces) {
  int nq = 0;
  for (const auto& s : arm.segments) nq += 2 * s.sections;
  const int nc = static_cast<int>(3 * arm.segments.size());
  const int min_samples = std::max(o.min_window_samples, o.smoothing.degree + 2);
  int longest = 0;
  std::string longest_in;
  for (const auto& log : logs) {
    if (!log.has_q())
      throw std::invalid_argument(fmt::format(
          "identify: {} {}: no q columns; --fit {} needs the arm's curvature logged (q<i>_rad, "
          "or the lab's q_i)",
          flag, log.source, need_pieces ? "dynamics/twin" : "dynamics"));
    if (log.q.cols() != nq)
      throw std::invalid_argument(fmt::format("identify: {} {}: {} q columns, the arm {} has {}",
                                              flag, log.source, log.q.cols(), arm.name, nq));
    if (log.num_chambers() != nc)
      throw std::invalid_argument(fmt::format(
          "identify: {} {}: {} chamber pressure columns, the arm {} has {} chambers", flag,
          log.source, log.num_chambers(), arm.name, nc));
    for (auto [b, e] : log.ContiguousPieces(o.max_gap_s))
      if (e - b > longest) longest = e - b, longest_in = log.source;
  }
  if (need_pieces && longest < min_samples)
    throw std::invalid_argument(fmt::format(
        "identify: no piece of the {} file(s) to fit: every stretch between sample gaps longer "
        "than --max-gap {:g} s (and skipped rows) has fewer than {} samples (the longest has {}, "
        "in {}); raise --max-gap or check the timestamps",
        flag, o.max_gap_s, min_samples, longest, longest_in));
}

void PrintValidation(const char* what, const ValveValidation& en, const ValveValidation& ei,
                     double delta) {
  fmt::print("{} pressure prediction RMSE ({} samples): nominal {:.1f} Pa, identified {:.1f} Pa, "
             "ratio {:.3f}; robust (Huber {:.0f} Pa) RMS: nominal {:.1f} Pa, identified {:.1f} "
             "Pa, ratio {:.3f}\n",
             what, ei.samples, en.rmse_pa, ei.rmse_pa, en.rmse_pa > 0 ? ei.rmse_pa / en.rmse_pa : 0.0,
             delta, en.robust_rms_pa, ei.robust_rms_pa,
             en.robust_rms_pa > 0 ? ei.robust_rms_pa / en.robust_rms_pa : 0.0);
  for (size_t c = 0; c < ei.chambers.size(); ++c)
    fmt::print("  chamber {}: {} samples, RMSE nominal {:.1f} Pa, identified {:.1f} Pa; robust "
               "nominal {:.1f} Pa, identified {:.1f} Pa\n",
               c, ei.chambers[c].samples, en.chambers[c].rmse_pa, ei.chambers[c].rmse_pa,
               en.chambers[c].robust_rms_pa, ei.chambers[c].robust_rms_pa);
}

int RunPressure(const IdentifyArgs& args, const ArmParams& nominal, Progress& progress) {
  RefuseTrainingLogsAsValidation(args.logs, args.validate);
  std::vector<TimeSeriesLog> logs = ReadLogs(args.logs, nominal, progress);
  // Every input is read before the fit, so a bad --validate file fails before the fit is written.
  const std::vector<TimeSeriesLog> held = ReadLogs(args.validate, nominal, progress);
  const int nc = logs.front().num_chambers();
  ValveHoldout split;
  if (args.holdout == "last-step") {
    split = HoldOutLastStep(logs, args.pressure_fit.min_excitation_pa);
  } else {
    split.train = ChamberSamples::All(logs, nc);
  }
  PressureFitOptions po = args.pressure_fit;
  po.progress = progress.Callback();
  PressureFitResult fit = FitPressureDynamics(logs, po, split.train);
  ArmParams out = nominal;
  if (static_cast<int>(nominal.valves.size()) != static_cast<int>(fit.chambers.size()))
    throw std::invalid_argument(fmt::format("the logs have {} chambers, the arm {}",
                                            fit.chambers.size(), nominal.valves.size()));
  fmt::print("pressure dynamics (first-order lag + dead time) from {} log(s)\n", logs.size());
  if (args.holdout == "last-step") {
    fmt::print("--holdout last-step: each chamber's last command step is held out of the fit\n");
    fmt::print("{}", split.Describe(logs));
  } else {
    fmt::print("fitted on all samples of the --log file(s); nothing held out\n");
  }
  fmt::print("{}", fit.Report());
  for (const auto& c : fit.chambers) {
    if (!c.excited || !c.converged) {
      fmt::print("chamber {}: kept nominal tau_s {} dead_time_s {} ({})\n", c.chamber,
                 nominal.valves[c.chamber].tau_s, nominal.valves[c.chamber].dead_time_s,
                 c.excited ? "fit did not converge" : "not excited");
      continue;
    }
    out.valves[c.chamber] = {c.tau_s, c.dead_time_s};
  }
  ArmModel::FromParams(out, args.out);  // validates
  SaveArmParams(out, args.out);
  fmt::print("wrote {}\n", args.out);
  const double delta = args.pressure_fit.huber_delta_pa;
  if (args.holdout == "last-step") {
    PrintValidation("held-out (last step of each chamber, not fitted)",
                    ValidateValves(logs, nominal.valves, delta, split.validate),
                    ValidateValves(logs, out.valves, delta, split.validate), delta);
  }
  if (!held.empty()) {
    PrintValidation("held-out (--validate logs)", ValidateValves(held, nominal.valves, delta),
                    ValidateValves(held, out.valves, delta), delta);
  }
  return 0;
}

int RunDynamics(const IdentifyArgs& args, const ArmParams& nominal, Progress& progress) {
  RefuseTrainingLogsAsValidation(args.logs, args.validate);
  std::vector<TimeSeriesLog> logs = ReadLogs(args.logs, nominal, progress);
  // Every input is read before the fit, so a bad --validate file fails before the fit is written.
  const std::vector<TimeSeriesLog> held = ReadLogs(args.validate, nominal, progress);
  CheckArmLogs(logs, "--log", nominal, args.arm_fit, true);
  CheckArmLogs(held, "--validate", nominal, args.arm_fit, false);
  ArmFitOptions o = args.arm_fit;
  o.fit_chamber_directions = args.directions;
  o.fit_stiffness = !args.fix_stiffness;
  o.fit_damping = !args.fix_damping;
  o.fit_actuation = !args.fix_actuation;
  std::string why;
  if (!o.IsValid(&why)) throw UsageError("identify: " + why);
  // The fit says its stages and every 20th iteration as "identify: <stage>" lines, whatever
  // --progress says (they are few); --quiet: none.
  if (!progress.quiet())
    o.progress = [](const std::string& line) { fmt::print(stderr, "identify: {}\n", line); };
  ArmFitResult fit = FitArmDynamics(nominal, logs, o);
  fmt::print("arm dynamics from {} log(s) (equation error, then output error over {} s "
             "windows)\n",
             logs.size(), o.window_s);
  fmt::print("{}", fit.Report());
  fmt::print("nominal:\n");
  for (size_t s = 0; s < nominal.segments.size(); ++s)
    fmt::print("{:>7} {:>13.5g} {:>25.5g} {:>25.5g}\n", s,
               nominal.segments[s].stiffness_nm_per_rad, nominal.segments[s].damping_nms_per_rad,
               nominal.segments[s].actuation_gain_nm_per_pa);
  if (!fit.usable)
    throw std::runtime_error(fmt::format("identify: the fit to {} failed: {}", Join(args.logs),
                                         fit.failure));
  if (!fit.converged)
    fmt::print(stderr, "warning: the fit stopped at the iteration limit (--max-iterations)\n");
  ArmModel identified = ArmModel::FromParams(fit.params, args.out);  // validates
  SaveArmParams(fit.params, args.out);
  fmt::print("wrote {}\n", args.out);
  const ArmModel nominal_model = ArmModel::FromParams(nominal, args.arm);
  PredictionOptions po = args.prediction;
  po.progress = progress.Callback();
  auto compare = [&](const char* what, const std::vector<TimeSeriesLog>& set) {
    PredictionError en = MultiStepPredictionError(nominal_model, set, po);
    PredictionError ei = MultiStepPredictionError(identified, set, po);
    fmt::print("{} {:.2f} s prediction RMSE: nominal {:.5f} rad, identified {:.5f} rad, ratio "
               "{:.3f} ({} windows, diverged {} / {})\n",
               what, args.prediction.horizon_s, en.rmse_rad, ei.rmse_rad,
               en.rmse_rad > 0 ? ei.rmse_rad / en.rmse_rad : 0.0, ei.windows, en.diverged,
               ei.diverged);
  };
  compare("training", logs);
  if (!held.empty()) compare("held-out", held);
  return 0;
}

// --fit twin: the three parts of config/plants/twin.yaml from the valve log and the fit logs.
int RunTwin(const IdentifyArgs& args, const ArmParams& arm, Progress& progress) {
  namespace fs = std::filesystem;
  if (args.holdout != "none") throw UsageError("identify: --holdout applies to --fit pressure only");
  if (args.valve_log.empty())
    throw UsageError("identify: --fit twin needs --valve-log (data/sopra/valve_step_log.csv)");
  if (!args.validate.empty())
    throw UsageError("identify: --fit twin has no --validate (it fits on --log only)");
  const std::vector<TimeSeriesLog> valve_logs = ReadLogs({args.valve_log}, arm, progress);
  const std::vector<TimeSeriesLog> logs = ReadLogs(args.logs, arm, progress);
  CheckArmLogs(logs, "--log", arm, args.arm_fit, true);
  const ArmModel model = ArmModel::FromParams(arm, args.arm);
  fmt::print("twin fit: arm {}, valve log {}, {} closed-loop log(s)\n\n", args.arm, args.valve_log,
             logs.size());

  // (a) valves.
  TwinValveFitOptions vo;
  vo.huber_delta_pa = args.pressure_fit.huber_delta_pa;
  vo.max_dead_time_s = args.pressure_fit.max_dead_time_s;
  const TwinValveFit valves = FitTwinValves(valve_logs, arm.p_max_pa, vo);
  fmt::print("valve_response: lead k, tau_o -> dead time -> lag tau (Ceres, Huber {:.0f} Pa); RMS "
             "over {:g} s after each rise / fall and over all samples, first-order-plus-dead-time "
             "fit (pressure_fit) -> twin model\n{}\n",
             vo.huber_delta_pa, vo.transient_s, valves.Report());

  // (b) measurement.
  SmoothingOptions narrow;
  narrow.half_window_s = 0.0;  // the narrowest: min_half_samples each side
  const QNoiseEstimate noise = EstimateQNoise(logs, narrow, args.arm_fit.max_gap_s);
  const DropoutEstimate drops = EstimateDropouts(logs);
  PredictionOptions po = args.prediction;
  po.horizon_s = 0.5;
  po.progress = progress.Callback();
  const LatencyCurve lat = FitLatency(model, logs, po);
  fmt::print("measurement:\n  q noise (residual about a {}-point cubic smooth, / sqrt({:.3f}) for "
             "the smoother, {} samples): raw RMS {} rad -> sigma {} rad\n",
             2 * narrow.min_half_samples + 1, noise.variance_factor, noise.samples,
             fmt::format("{:.5f}", fmt::join(noise.raw_rms_rad, ", ")),
             fmt::format("{:.5f}", fmt::join(noise.sigma_rad, ", ")));
  fmt::print("  dropouts: {}: rate {:.4f} Hz, mean {:.3f} s\n", drops.basis, drops.rate_hz,
             drops.mean_s);
  // The logged tip is the lab's, without the last connector (the twin's tip_connector: false).
  ArmParams lab_tip = arm;
  lab_tip.segments.back().connector_length_m = 0;
  TipOffsetFit tip;
  const bool any_tip = std::any_of(logs.begin(), logs.end(),
                                   [](const TimeSeriesLog& l) { return l.has_tip(); });
  if (any_tip) {
    tip = FitTipOffset(ArmModel::FromParams(lab_tip), logs, args.arm_fit.max_gap_s, noise.sigma_rad);
    fmt::print("{}", tip.Report());
  } else {
    fmt::print("  tip offset: no log has tip columns; no tip_offset written\n");
  }
  const bool q_noise_from_tip = args.twin_q_noise == "tip" && any_tip;
  if (args.twin_q_noise == "tip" && !any_tip)
    fmt::print("  q noise: no log has tip columns; the smoothing estimate is written\n");
  fmt::print("  q noise written: {} rad ({})\n",
             fmt::format("{:.5f}", fmt::join(q_noise_from_tip ? tip.q_noise_rad : noise.sigma_rad,
                                             ", ")),
             q_noise_from_tip ? "from the tip offset's white part" : "the smoothing estimate");
  const Eigen::VectorXd q_noise = q_noise_from_tip ? tip.q_noise_rad : noise.sigma_rad;
  fmt::print("  latency: 0.5 s open-loop prediction RMSE of the identified arm vs L:\n");
  for (size_t i = 0; i < lat.latency_s.size(); ++i)
    fmt::print("    L {:.2f} s  {:.5f} rad\n", lat.latency_s[i], lat.rmse_rad[i]);
  fmt::print("  minimum at L = {:.2f} s ({:.5f} rad; the curve varies by {:.1f} %; each log's own "
             "minimum: {} s){}\n\n",
             lat.best_s, lat.best_rmse_rad, 100 * lat.relative_range,
             fmt::format("{:.2f}", fmt::join(lat.per_log_best_s, ", ")),
             lat.flat ? ": FLAT within noise, the minimum is not a reliable latency" : "");

  // (b') the arm from run to run: each log's own stiffness.
  ArmFitOptions avo = args.arm_fit;
  if (!progress.quiet())
    avo.progress = [](const std::string& line) { fmt::print(stderr, "identify: {}\n", line); };
  const ArmVariationFit variation = FitArmVariation(arm, logs, avo);
  fmt::print("{}\n", variation.Report());

  // (c) disturbance.
  DisturbanceFitOptions dop;
  dop.smoothing = args.arm_fit.smoothing;
  dop.max_gap_s = args.arm_fit.max_gap_s;
  dop.progress = progress.Callback();
  // On the arm the twin runs: with the damping part on (--damping-scale), its damping scaled.
  ArmParams driven = arm;
  if (args.twin_damping_scale > 0)
    for (SegmentParams& segment : driven.segments)
      segment.damping_nms_per_rad *= args.twin_damping_scale;
  const DisturbanceFit dist =
      FitDisturbance(ArmModel::FromParams(driven, args.arm), logs, q_noise, dop);
  fmt::print("disturbance: coloured generalised force fitted to the identified arm's open-loop "
             "prediction error{}\n{}\n",
             args.twin_damping_scale > 0
                 ? fmt::format(" (the arm's damping times {:g}, the damping part's)",
                               args.twin_damping_scale)
                 : std::string(),
             dist.Report());

  TwinParams tp;
  std::error_code ec;
  const fs::path out_dir = fs::absolute(fs::path(args.out)).parent_path();
  fs::path rel = fs::relative(fs::absolute(ResolveResource(args.arm)), out_dir, ec);
  tp.arm_file = ec || rel.empty() ? fs::absolute(ResolveResource(args.arm)).string() : rel.string();
  tp.disturbance_std_nm = dist.std_nm;
  tp.disturbance_correlation_time_s = dist.correlation_time_s;
  tp.disturbance_step_s = dop.step_s;
  for (size_t c = 0; c < valves.chambers.size(); ++c) {
    ValveResponse v;
    v.tau_s = arm.valves[c].tau_s;
    v.dead_time_s = arm.valves[c].dead_time_s;
    v.saturation_pa = arm.p_max_pa;
    if (valves.chambers[c].excited && valves.chambers[c].converged) v = valves.chambers[c].valve;
    tp.valves.push_back(v);
  }
  tp.q_noise_rad = q_noise;
  tp.latency_s = lat.best_s;
  tp.dropout_rate_hz = drops.rate_hz;
  tp.dropout_mean_s = drops.mean_s;
  tp.tip = tip;
  tp.damping_scale = args.twin_damping_scale;
  tp.stiffness_log_std = variation.log_std;
  // The shipped residual (fitted by --fit residual on the same logs), named relative to the
  // output like the arm; left out where this installation has none.
  const fs::path residual = ResolveResource("config/residuals/sopra_identified.yaml");
  if (fs::is_regular_file(residual, ec)) {
    rel = fs::relative(fs::absolute(residual), out_dir, ec);
    tp.residual_file = ec || rel.empty() ? fs::absolute(residual).string() : rel.string();
  }
  const std::string provenance = fmt::format(
      "Fitted by `softmpc identify --fit twin --arm {}{}{} --valve-log {} --log {}`.", args.arm,
      args.twin_damping_scale > 0 ? fmt::format(" --damping-scale {:g}", args.twin_damping_scale)
                                  : std::string(),
      args.twin_q_noise != "tip" ? " --q-noise " + args.twin_q_noise : std::string(),
      args.valve_log, Join(args.logs));
  std::ofstream f(args.out);
  f << TwinYaml(tp, provenance);
  if (!f) throw std::runtime_error("identify: could not write " + args.out);
  fmt::print("wrote {}\n", args.out);
  return 0;
}

// The learned models' fits (residual, koopman) refuse --holdout, a --validate file that is a
// --log, and a horizon that is not > 0.
void CheckLearnedFitArgs(const IdentifyArgs& args) {
  if (args.holdout != "none") throw UsageError("identify: --holdout applies to --fit pressure only");
  RefuseTrainingLogsAsValidation(args.logs, args.validate);
  for (double h : args.horizons)
    if (!(h > 0)) throw UsageError(fmt::format("--horizons: every horizon must be > 0, got {:g}", h));
}

// The files of a learned model's fit, as its provenance mapping starts: arm, logs (fitted on),
// validate (scored on).
std::string FilesProvenance(const IdentifyArgs& args) {
  std::string prov = fmt::format("arm: \"{}\"\n", args.arm);
  prov += "logs:\n";
  for (const auto& l : args.logs) prov += fmt::format("  - \"{}\"\n", l);
  if (!args.validate.empty()) {
    prov += "validate:\n";
    for (const auto& l : args.validate) prov += fmt::format("  - \"{}\"\n", l);
  }
  return prov;
}

// --fit residual: the learned residual of --arm's equation of motion on the --log files
// (identification/residual_fit.h), written as a residual YAML (model/residual_model.h); then the
// open-loop prediction error of --arm with and without it (and of --baseline-arm) on the --log
// and --validate files at each --horizons.
int RunResidual(const IdentifyArgs& args, const ArmParams& arm, Progress& progress) {
  CheckLearnedFitArgs(args);
  ResidualFitOptions ro;
  ResidualSelectionOptions so;
  const std::string options_file = ResolveResource(args.residual_options);
  LoadResidualFitOptions(LoadYamlFile(options_file), options_file, &ro, &so);
  if (!args.select.empty()) so.method = args.select;
  if (so.method == "cv" && so.candidates.empty())
    throw UsageError("identify: --select cv needs selection.candidates in " + args.residual_options);
  if (so.method == "cv" && args.logs.size() < 2)
    throw UsageError("identify: --select cv (leave one --log out) needs at least 2 --log files");
  const std::vector<TimeSeriesLog> logs = ReadLogs(args.logs, arm, progress);
  const std::vector<TimeSeriesLog> held = ReadLogs(args.validate, arm, progress);
  const ArmModel model = ArmModel::FromParams(arm, args.arm);
  std::unique_ptr<ArmModel> baseline;
  if (!args.baseline_arm.empty())
    baseline = std::make_unique<ArmModel>(ArmModel::FromYaml(ResolveResource(args.baseline_arm)));
  if (baseline && (baseline->nq() != model.nq() || baseline->nu() != model.nu()))
    throw UsageError("identify: --baseline-arm " + args.baseline_arm +
                     " has another structure than --arm");
  // The selection reads the --log files only (never --validate): leave one out, score, choose.
  ResidualSelection selection;
  if (so.method == "cv") {
    selection = SelectResidualOptions(model, logs, so, args.prediction, progress.Callback());
    fmt::print("selection: leave-one-log-out over the {} --log files, {:.2f} s prediction RMSE "
               "pooled over the folds (physics alone {:.5f} rad, diverged {} of {} windows):\n",
               logs.size(), so.horizon_s, selection.physics.rmse_rad, selection.physics.diverged,
               selection.physics.windows);
    for (std::size_t c = 0; c < selection.scores.size(); ++c) {
      const auto& sc = selection.scores[c];
      fmt::print("  {} {:.5f} rad (diverged {}){}{}  {}\n", static_cast<int>(c) == selection.chosen ? "*" : " ",
                 sc.rmse_rad, sc.diverged, sc.eligible ? "" : " not eligible",
                 sc.failure.empty() ? "" : " (" + sc.failure + ")", sc.label);
    }
    if (selection.chosen < 0)
      throw std::runtime_error("identify: no selection candidate is eligible (every one diverges "
                               "more often than the physics alone or fails to fit)");
    ro = so.candidates[selection.chosen].options;
  }
  const ResidualSamples fit_samples =
      EquationErrorSamples(model, logs, ro.smoothing, ro.max_gap_s);
  ResidualModel residual = FitResidualOn(model, logs, ro);
  const ResidualModel zero = ResidualModel::Zero(model.nq(), model.nu());
  fmt::print("residual of {} by {} ({} features, {} {}, {}, ridge {:g}) on {} samples of "
             "{} log(s)\n",
             args.arm, ro.target == "prediction_error" ? fmt::format("prediction error over {:g} s windows", ro.window_s) : "equation error",
             residual.num_features(), ro.features,
             ro.features == "polynomial" ? fmt::format("degree {}", ro.degree)
                                         : fmt::format("bandwidth {:g} seed {}",
                                                       ro.fourier_bandwidth, ro.seed),
             ro.use_velocity ? "inputs q, dq, u" : "inputs q, u", ro.ridge, fit_samples.size(), logs.size());
  auto vec = [](const Eigen::VectorXd& v) {
    std::vector<double> x(v.data(), v.data() + v.size());
    return fmt::format("{:.5f}", fmt::join(x, ", "));
  };
  fmt::print("equation error RMS per coordinate (N m), fit logs: physics {}, physics + residual {} "
             "(std_nm {})\n",
             vec(ResidualRms(zero, fit_samples)), vec(ResidualRms(residual, fit_samples)),
             vec(residual.std_nm()));
  Eigen::VectorXd held_rms;
  if (!held.empty()) {
    const ResidualSamples hs = EquationErrorSamples(model, held, ro.smoothing, ro.max_gap_s);
    held_rms = ResidualRms(residual, hs);
    fmt::print("equation error RMS per coordinate (N m), --validate logs: physics {}, physics + "
               "residual {}\n",
               vec(ResidualRms(zero, hs)), vec(held_rms));
  }
  std::string prov = FilesProvenance(args);
  prov += fmt::format("options: \"{}\"\n", args.residual_options);
  prov += fmt::format("target: {}\n", ro.target);
  if (ro.target == "prediction_error")
    prov += fmt::format("window_s: {:.17g}\nstride_s: {:.17g}\n", ro.window_s, ro.stride_s);
  prov += fmt::format("features: {}\nuse_velocity: {}\n", ro.features, ro.use_velocity);
  if (ro.features == "polynomial")
    prov += fmt::format("degree: {}\nseeds: []\n", ro.degree);
  else
    prov += fmt::format("fourier_bandwidth: {:.17g}\nseeds: [{}]\n", ro.fourier_bandwidth, ro.seed);
  prov += fmt::format("ridge: {:.17g}\n", ro.ridge);
  prov += fmt::format("smoothing: {{half_window_s: {:.17g}, min_half_samples: {}, degree: {}}}\n",
                      ro.smoothing.half_window_s, ro.smoothing.min_half_samples,
                      ro.smoothing.degree);
  prov += fmt::format("max_gap_s: {:.17g}\nsamples: {}\n", ro.max_gap_s, fit_samples.size());
  if (so.method == "cv") {
    prov += fmt::format("selection:\n  method: cv\n  horizon_s: {:.17g}\n  stride_s: {:.17g}\n",
                        so.horizon_s, so.stride_s);
    prov += "  logs:\n";
    for (const auto& l : selection.logs) prov += fmt::format("    - \"{}\"\n", l);
    prov += fmt::format("  physics_rmse_rad: {:.17g}\n  chosen: {}\n  candidates:\n",
                        selection.physics.rmse_rad, selection.chosen);
    for (const auto& sc : selection.scores)
      prov += fmt::format("    - {{label: \"{}\", rmse_rad: {:.17g}, windows: {}, diverged: {}, "
                          "eligible: {}}}\n",
                          sc.label, sc.rmse_rad, sc.windows, sc.diverged, sc.eligible);
  } else {
    prov += "selection:\n  method: none\n";
  }
  if (held_rms.size() > 0) {
    prov += "validate_rms_nm: [";
    for (int i = 0; i < held_rms.size(); ++i) prov += fmt::format("{}{:.17g}", i ? ", " : "", held_rms[i]);
    prov += "]\n";
  }
  residual.provenance_yaml = prov;
  SaveResidualModel(residual, args.out);
  fmt::print("wrote {}\n", args.out);
  std::vector<double> horizons = args.horizons;
  if (horizons.empty()) horizons = {args.prediction.horizon_s};
  auto compare = [&](const char* what, const std::vector<TimeSeriesLog>& set) {
    for (double h : horizons) {
      PredictionOptions po = args.prediction;
      po.horizon_s = h;
      std::string line = fmt::format("{} {:.2f} s prediction RMSE:", what, h);
      if (baseline) {
        const PredictionError eb = MultiStepPredictionError(*baseline, set, po);
        line += fmt::format(" baseline {:.5f} rad (diverged {}),", eb.rmse_rad, eb.diverged);
      }
      const PredictionError ep = MultiStepPredictionError(model, set, po);
      const PredictionError er = MultiStepPredictionError(model, &residual, set, po);
      line += fmt::format(" physics {:.5f} rad (diverged {}), physics + residual {:.5f} rad "
                          "(diverged {}), ratio {:.3f} ({} windows)",
                          ep.rmse_rad, ep.diverged, er.rmse_rad, er.diverged,
                          ep.rmse_rad > 0 ? er.rmse_rad / ep.rmse_rad : 0.0, er.windows);
      fmt::print("{}\n", line);
    }
  };
  compare("training", logs);
  if (!held.empty()) compare("held-out", held);
  return 0;
}

// --fit koopman: the lifted linear model (identification/koopman_fit.h) by EDMD on the --log
// files, written as a Koopman YAML (model/koopman_model.h); then its open-loop prediction error
// of q on the --log and --validate files at each --horizons (and, with --baseline-arm, nothing
// else: the physics models' numbers come from --fit residual's report).
int RunKoopman(const IdentifyArgs& args, const ArmParams& arm, Progress& progress) {
  CheckLearnedFitArgs(args);
  KoopmanFitOptions ko;
  KoopmanSelectionOptions so;
  const std::string options_file = ResolveResource(args.koopman_options);
  LoadKoopmanFitOptions(LoadYamlFile(options_file), options_file, &ko, &so);
  if (!args.select.empty()) so.method = args.select;
  if (so.method == "cv" && so.candidates.empty())
    throw UsageError("identify: --select cv needs selection.candidates in " + args.koopman_options);
  if (so.method == "cv" && args.logs.size() < 2)
    throw UsageError("identify: --select cv (leave one --log out) needs at least 2 --log files");
  const std::vector<TimeSeriesLog> logs = ReadLogs(args.logs, arm, progress);
  const std::vector<TimeSeriesLog> held = ReadLogs(args.validate, arm, progress);
  const ArmModel model = ArmModel::FromParams(arm, args.arm);
  // The selection reads the --log files only (never --validate): leave one out, score, choose.
  KoopmanSelection selection;
  if (so.method == "cv") {
    selection = SelectKoopmanOptions(model, logs, so, progress.Callback());
    fmt::print("selection: leave-one-log-out over the {} --log files, {:.2f} s prediction RMSE "
               "pooled over the folds:\n",
               logs.size(), so.horizon_s);
    for (std::size_t c = 0; c < selection.scores.size(); ++c) {
      const auto& sc = selection.scores[c];
      fmt::print("  {} {:.5f} rad{}{}  {}\n", static_cast<int>(c) == selection.chosen ? "*" : " ",
                 sc.rmse_rad, sc.eligible ? "" : " not eligible",
                 sc.failure.empty() ? "" : " (" + sc.failure + ")", sc.label);
    }
    if (selection.chosen < 0)
      throw std::runtime_error("identify: no selection candidate is eligible (every one fails to "
                               "fit or predict)");
    ko = so.candidates[selection.chosen].options;
  }
  KoopmanModel km = FitKoopmanToLogs(model, logs, ko);
  fmt::print("koopman model of {} observables ({} features {}, {} delays, pressures {}, constant "
             "{}) at dt {:.6g} s, ridge {:g}, on {} log(s)\n",
             km.nz(), km.dictionary.num_features(), ko.features, ko.delays, ko.pressures,
             ko.constant, ko.dt_s, ko.ridge, logs.size());
  std::string prov = FilesProvenance(args);
  prov += fmt::format("options: \"{}\"\n", args.koopman_options);
  prov += fmt::format("features: {}\ndelays: {}\npressures: {}\nconstant: {}\n", ko.features,
                      ko.delays, ko.pressures, ko.constant);
  if (ko.features == "rbf")
    prov += fmt::format("rbf_centres: {}\nrbf_width: {:.17g}\nseeds: [{}]\n", ko.rbf_centres,
                        ko.rbf_width, ko.seed);
  else
    prov += fmt::format("degree: {}\nseeds: []\n", ko.degree);
  prov += fmt::format("ridge: {:.17g}\nmax_gap_s: {:.17g}\n", ko.ridge, ko.max_gap_s);
  if (so.method == "cv") {
    prov += fmt::format("selection:\n  method: cv\n  horizon_s: {:.17g}\n  stride_s: {:.17g}\n",
                        so.horizon_s, so.stride_s);
    prov += "  logs:\n";
    for (const auto& l : selection.logs) prov += fmt::format("    - \"{}\"\n", l);
    prov += fmt::format("  chosen: {}\n  candidates:\n", selection.chosen);
    for (const auto& sc : selection.scores)
      prov += fmt::format("    - {{label: \"{}\", rmse_rad: {:.17g}, windows: {}, eligible: {}}}\n",
                          sc.label, sc.rmse_rad, sc.windows, sc.eligible);
  } else {
    prov += "selection:\n  method: none\n";
  }
  km.provenance_yaml = prov;
  SaveKoopmanModel(km, args.out);
  fmt::print("wrote {}\n", args.out);
  std::vector<double> horizons = args.horizons;
  if (horizons.empty()) horizons = {args.prediction.horizon_s};
  auto report = [&](const char* what, const std::vector<TimeSeriesLog>& set) {
    for (double h : horizons) {
      const KoopmanPredictionError e =
          KoopmanMultiStepError(model, km, set, h, args.prediction.stride_s, ko.max_gap_s);
      const int steps = std::max(1, static_cast<int>(std::lround(h / km.dt_s)));
      fmt::print("{} {:.2f} s prediction RMSE: koopman {:.5f} rad ({} windows of {} steps, "
                 "{:.3f} s)\n",
                 what, h, e.rmse_rad, e.windows, steps, steps * km.dt_s);
    }
  };
  report("training", logs);
  if (!held.empty()) report("held-out", held);
  return 0;
}

// The options' own checks before any work, each message naming the flag that sets the value
// (the libraries name their struct fields: "huber_delta_pa must be > 0").
void CheckFlagValues(const IdentifyArgs& args) {
  static const std::pair<const char*, const char*> kFlagOf[] = {
      {"huber_delta_pa", "--huber"},        {"max_dead_time_s", "--max-dead-time"},
      {"horizon_s", "--horizon"},           {"window_s", "--window"},
      {"max_gap_s", "--max-gap"},           {"half_window_s", "--smoothing-window"},
      {"prior std devs", "--prior-log-std"}, {"max_iterations", "--max-iterations"},
      {"num_threads", "--threads"}};
  auto check = [](bool ok, const std::string& why) {
    if (ok) return;
    for (const auto& [field, flag] : kFlagOf) {
      if (why.rfind(field, 0) == 0)
        throw UsageError(fmt::format("{}:{}", flag, why.substr(std::strlen(field))));
    }
    throw UsageError(why);
  };
  std::string why;
  check(args.pressure_fit.IsValid(&why), why);
  check(args.arm_fit.IsValid(&why), why);
  check(args.prediction.IsValid(&why), why);
}

// The libraries name their own functions and option structs ("FitDisturbance: no window fits
// in the logs"); what reaches the user names the command and its inputs instead.
[[noreturn]] void RethrowForUser(const std::exception& e, const IdentifyArgs& args) {
  const std::string what = e.what();
  const size_t colon = what.find(": ");
  bool library = colon != std::string::npos && colon > 0 && std::isupper(static_cast<unsigned char>(what[0]));
  for (size_t i = 0; library && i < colon; ++i)
    library = std::isalnum(static_cast<unsigned char>(what[i]));
  if (!library) throw;
  throw std::invalid_argument(fmt::format("identify --fit {} on {}: {}", args.fit,
                                          Join(args.logs), what.substr(colon + 2)));
}

int RunIdentify(const IdentifyArgs& args) {
  CheckFlagValues(args);
  if (args.fit == "dynamics" && args.holdout != "none")
    throw UsageError("identify: --holdout applies to --fit pressure only");
  const ArmParams nominal = LoadArmParams(ResolveResource(args.arm));
  CheckOutput(args.out);
  Progress progress(args.progress_s, args.quiet);
  CheckInputs(args, progress);
  try {
    if (args.fit == "pressure") return RunPressure(args, nominal, progress);
    if (args.fit == "twin") return RunTwin(args, nominal, progress);
    if (args.fit == "residual") return RunResidual(args, nominal, progress);
    if (args.fit == "koopman") return RunKoopman(args, nominal, progress);
    return RunDynamics(args, nominal, progress);
  } catch (const LogError&) {
    throw;  // names its file and line already
  } catch (const std::invalid_argument& e) {
    RethrowForUser(e, args);
  } catch (const std::runtime_error& e) {
    RethrowForUser(e, args);
  }
}

const CommandRegistrar kIdentify("identify", [](CLI::App& parent) {
  auto args = std::make_shared<IdentifyArgs>();
  CLI::App* sub = parent.add_subcommand(
      "identify", "Fit valve or arm dynamics to logs and write the identified arm YAML");
  sub->add_option("--arm", args->arm, "Nominal arm YAML (starting point, masses, geometry)")
      ->capture_default_str();
  sub->add_option("--log", args->logs,
                  "Log CSV to fit (softmpc run log, lab valve_step_log or MPC_logger); repeatable")
      ->required();
  sub->add_option("--fit", args->fit,
                  "What to fit: pressure (valves), dynamics (k, d, a) or twin (the twin plant's "
                  "valve response, measurement and disturbance; --out is a plant YAML) or "
                  "residual (a learned residual force of --arm; --out is a residual YAML) or koopman (a "
                  "lifted linear model by EDMD; --out is a Koopman YAML)")
      ->required()
      ->check(CLI::IsMember({"pressure", "dynamics", "twin", "residual", "koopman"}));
  sub->add_option("--koopman-options", args->koopman_options,
                  "koopman: the fit's options (dictionary, delays, ridge, period)")
      ->capture_default_str();
  sub->add_option("--residual-options", args->residual_options,
                  "residual: the fit's options (features, ridge, smoothing)")
      ->capture_default_str();
  sub->add_option("--select", args->select,
                  "residual, koopman: none (the options as given) or cv (choose among the options file's "
                  "selection.candidates by leave-one-log-out over the --log files, never "
                  "--validate; then refit on all --log files); default the file's "
                  "selection.method")
      ->check(CLI::IsMember({"none", "cv"}));
  sub->add_option("--baseline-arm", args->baseline_arm,
                  "residual: also report this arm's prediction error (e.g. the nominal arm)");
  sub->add_option("--horizons", args->horizons,
                  "residual, koopman: prediction horizons of the report (s; default --horizon)");
  sub->add_option("--valve-log", args->valve_log,
                  "twin: the valve step log (data/sopra/valve_step_log.csv)");
  sub->add_option("--damping-scale", args->twin_damping_scale,
                  "twin: the damping part's scale, as the figure twin_damping fitted it in closed "
                  "loop (omitted: the part written off)")
      ->check(CLI::Range(1e-3, 100.0));
  sub->add_option("--q-noise", args->twin_q_noise,
                  "twin: the q noise written, from the logged tip against the kinematics of the "
                  "logged q (tip; smoothing where no log has a tip) or from the residual about a "
                  "smooth of q (smoothing: an upper bound, the arm's fast motion counted as noise)")
      ->check(CLI::IsMember({"tip", "smoothing"}));
  sub->add_option("--out", args->out, "Identified arm YAML to write")->required();
  sub->add_option("--validate", args->validate,
                  "Held-out log(s) to compare identified vs nominal (not a --log file)");
  sub->add_option("--holdout", args->holdout,
                  "pressure: none, or last-step (hold each chamber's last command step out of "
                  "the fit and validate on it)")
      ->capture_default_str()
      ->check(CLI::IsMember({"none", "last-step"}));
  sub->add_flag("--directions", args->directions,
                "dynamics: also fit the chamber directions (angles of the columns of C)");
  sub->add_flag("--fix-stiffness", args->fix_stiffness, "dynamics: keep k_s nominal");
  sub->add_flag("--fix-damping", args->fix_damping, "dynamics: keep d_s nominal");
  sub->add_flag("--fix-actuation", args->fix_actuation, "dynamics: keep a_s nominal");
  sub->add_option("--window", args->arm_fit.window_s, "dynamics: shooting window (s)")
      ->capture_default_str();
  sub->add_option("--max-gap", args->arm_fit.max_gap_s,
                  "dynamics: split logs at sample gaps longer than this (s)")
      ->capture_default_str();
  sub->add_option("--smoothing-window", args->arm_fit.smoothing.half_window_s,
                  "dynamics: half width of the derivative smoothing window (s)")
      ->capture_default_str();
  sub->add_option("--prior-log-std", args->arm_fit.prior_log_std,
                  "dynamics: std dev of the weak prior on log k, log d, log a (0: off)")
      ->capture_default_str();
  sub->add_option("--max-iterations", args->arm_fit.max_iterations, "Ceres iterations per solve")
      ->capture_default_str();
  sub->add_option("--threads", args->arm_fit.num_threads, "Ceres threads")->capture_default_str();
  sub->add_option("--horizon", args->prediction.horizon_s, "Prediction horizon for the report (s)")
      ->capture_default_str();
  sub->add_option("--huber", args->pressure_fit.huber_delta_pa,
                  "pressure: Huber loss scale (Pa)")
      ->capture_default_str();
  sub->add_flag("--creep", args->pressure_fit.fit_creep,
                "pressure: also fit and report the lag + slow creep model");
  sub->add_option("--max-dead-time", args->pressure_fit.max_dead_time_s,
                  "pressure: upper bound of the dead time (s; at most the longest log piece)")
      ->capture_default_str();
  AddAllowLargeFlag(sub, &args->allow_large);
  sub->add_option("--progress", args->progress_s,
                  "Seconds between progress lines on stderr while a long read or fit runs (0: "
                  "every event; the arm fit says each stage and every 20th iteration whatever "
                  "the interval)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  sub->add_flag("--quiet,-q", args->quiet, "No progress or estimate on stderr");
  return CommandHandle{sub, [args] {
                         args->prediction.smoothing = args->arm_fit.smoothing;
                         args->prediction.max_gap_s = args->arm_fit.max_gap_s;
                         return RunIdentify(*args);
                       }};
});

}  // namespace
}  // namespace softmpc::app
