#include "realtime/plant_server.h"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "common/config_error.h"
#include "common/config_file.h"
#include "common/strict_reader.h"
#include "experiments/output.h"
#include "model/arm_model.h"
#include "realtime/served_controller.h"
#include "realtime/watchdog.h"
#include "realtime/wire.h"

namespace softmpc::realtime {

bool PlantServerOptions::IsValid(std::string* why) const {
  if (!(sensor_rate_hz >= 1 && sensor_rate_hz <= 2000)) {
    *why = fmt::format("sensor_rate_hz must be in [1, 2000], got {}", sensor_rate_hz);
    return false;
  }
  if (!(command_timeout_s > 0 && command_timeout_s <= 60)) {
    *why = fmt::format("command_timeout_s must be in (0, 60], got {}", command_timeout_s);
    return false;
  }
  if (safe_pressures_pa.size() == 0 || !safe_pressures_pa.allFinite() ||
      safe_pressures_pa.minCoeff() < 0) {
    *why = "safe_pressures_pa must be finite pressures >= 0";
    return false;
  }
  if (!(duration_s >= 0)) {
    *why = "duration_s must be >= 0";
    return false;
  }
  return faults.IsValid(why);
}

void ReadPlantServerConfig(const std::string& file, PlantServerOptions* o) {
  StrictReader r(LoadYamlFile(file), file);
  r.Read("sensor_rate_hz", &o->sensor_rate_hz, Bounds{1, 2000});
  r.Read("command_timeout_s", &o->command_timeout_s, Positive(60));
  if (r.Has("safe_pressures_pa")) {
    const YAML::Node n = r.Raw("safe_pressures_pa");
    if (n.IsScalar()) {
      o->safe_pressures_pa = Eigen::VectorXd::Constant(1, r.Number(n, "safe_pressures_pa"));
    } else if (n.IsSequence() && n.size() > 0) {
      o->safe_pressures_pa.resize(static_cast<int>(n.size()));
      for (std::size_t i = 0; i < n.size(); ++i)
        o->safe_pressures_pa[static_cast<int>(i)] =
            r.Number(n[i], IndexKey("safe_pressures_pa", i));
    } else {
      r.Fail("safe_pressures_pa", "expected a pressure (Pa) or a list of one per chamber");
    }
    if (o->safe_pressures_pa.minCoeff() < 0) r.Fail("safe_pressures_pa", "must be >= 0");
  }
  r.Finish();
}

Eigen::VectorXd ArmSafePressures(const std::string& arm_file) {
  const ArmParams arm = LoadArmParams(arm_file);  // checks the key (and the rest)
  const YAML::Node n = LoadYamlFile(arm_file)["safe_pressures_pa"];
  if (!n) return {};
  const int nc = 3 * static_cast<int>(arm.segments.size());
  Eigen::VectorXd out(nc);
  for (int i = 0; i < nc; ++i) out[i] = n.IsSequence() ? n[i].as<double>() : n.as<double>();
  return out;
}

namespace {

struct PlantRow {
  double t_s, plant_time_s;
  std::uint64_t meas_seq, cmd_seq;
  double cmd_age_s;
  bool safe;
  Eigen::Vector3d tip;
  Eigen::VectorXd applied, measured;
};

}  // namespace

int RunPlantServer(RunComponents& c, double plant_step_s, const PlantServerOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw std::invalid_argument("plant-server: " + why);
  if (!c.plant) throw std::invalid_argument("plant-server: no plant");
  Plant& plant = *c.plant;
  const int nc = 3 * plant.num_segments();
  Eigen::VectorXd safe = o.safe_pressures_pa.size() == 1
                             ? Eigen::VectorXd::Constant(nc, o.safe_pressures_pa[0])
                             : o.safe_pressures_pa;
  if (safe.size() != nc)
    throw ConfigError("plant-server", "safe_pressures_pa",
                      fmt::format("{} values for an arm of {} chambers", safe.size(), nc));
  const double p_max = c.p_max_pa > 0 ? c.p_max_pa : INFINITY;
  safe = safe.cwiseMin(p_max);

  namespace fs = std::filesystem;
  fs::create_directories(o.out);
  Publisher meas(o.measurements_endpoint, true, o.faults);
  Subscriber cmds(o.commands_endpoint, true);
  if (!o.endpoints_file.empty())
    WriteFileAtomic(o.endpoints_file,
                    FormatJson({{"measurements", meas.endpoint()}, {"commands", cmds.endpoint()}}));
  fmt::print("measurements {}\ncommands {}\n", meas.endpoint(), cmds.endpoint());
  std::fflush(stdout);
  if (!o.quiet)
    fmt::print(stderr, "softmpc plant-server: measurements {} commands {}\n", meas.endpoint(),
               cmds.endpoint());

  plant.Reset(c.initial);
  Eigen::VectorXd applied =
      c.initial_command.size() == nc ? c.initial_command : Eigen::VectorXd::Zero(nc);
  Receiver rx(MessageType::kCommand);
  Watchdog watchdog(static_cast<std::int64_t>(o.command_timeout_s * 1e9));
  std::vector<std::uint8_t> buf, frozen;
  buf.reserve(4096);
  WireMeasurement wm;
  WireCommand wc;
  Header h, out_h;
  out_h.session = NewSession();
  out_h.type = MessageType::kMeasurement;

  const std::int64_t period_ns = static_cast<std::int64_t>(std::llround(1e9 / o.sensor_rate_hz));
  const std::int64_t t0 = MonotonicNs();
  const double plant_t0 = plant.time();
  std::int64_t next_pub = t0;
  std::uint64_t applied_seq = 0;
  std::int64_t applied_rx_ns = -1;
  bool in_safe = false;
  long invalid = 0, hold_flags = 0, publish_misses = 0, integrations = 0;
  nlohmann::json trips = nlohmann::json::array();
  std::vector<PlantRow> rows;
  std::string status = "ok";
  const auto since = [&](std::int64_t t) { return static_cast<double>(t - t0) * 1e-9; };

  for (;;) {
    if (StopRequested().load()) break;
    std::int64_t now = MonotonicNs();
    if (o.duration_s > 0 && since(now) >= o.duration_s) break;
    std::int64_t wait = std::max<std::int64_t>(0, next_pub - now);
    const std::int64_t due = meas.NextDueIn();
    if (due >= 0) wait = std::min(wait, due);
    const bool got = cmds.Receive(&buf, wait == 0 ? 0 : wait);
    meas.Flush();
    now = MonotonicNs();

    // The plant catches up with the wall clock, holding what was applied.
    const double target = plant_t0 + since(now);
    const double span = target - plant.time();
    if (span > 1e-6) {
      const int n = std::max(1, static_cast<int>(std::ceil(span / plant_step_s - 1e-6)));
      const double hstep = span / n;
      for (int i = 0; i < n; ++i) {
        ++integrations;
        if (plant.Step(hstep, applied) == StepStatus::kIntegratorFailure) {
          status = "integrator failure";
          break;
        }
      }
      if (status != "ok") break;
    }

    if (got) {
      const DecodeStatus st = rx.Accept(buf.data(), buf.size(), &h, &wc);
      if (st == DecodeStatus::kOk) {
        if (wc.chamber_pressures.size() != nc || !wc.chamber_pressures.allFinite()) {
          ++invalid;  // well formed but not for this arm: logged, not applied
        } else {
          applied = wc.chamber_pressures.cwiseMax(0.0).cwiseMin(p_max);
          applied_seq = h.sequence;
          applied_rx_ns = now;
          if (wc.flags & kCommandHold) ++hold_flags;
          watchdog.Feed(now);
          if (in_safe) {
            in_safe = false;
            trips.back()["resumed_s"] = since(now);
          }
        }
      }
    }
    if (watchdog.Check(now) && !in_safe) {
      in_safe = true;
      applied = safe;
      trips.push_back({{"t_s", since(now)},
                       {"last_command_s", since(watchdog.last_event_ns())},
                       {"after_s", static_cast<double>(now - watchdog.last_event_ns()) * 1e-9}});
      if (!o.quiet)
        fmt::print(stderr, "softmpc plant-server: no command for {:.3f} s: safe pressures\n",
                   static_cast<double>(now - watchdog.last_event_ns()) * 1e-9);
    }

    if (now >= next_pub) {
      if (o.freeze_after_s >= 0 && since(now) >= o.freeze_after_s && !frozen.empty()) {
        meas.Send(frozen);  // the frozen sensor: the same message again
      } else {
        const Measurement& m = plant.Measure();
        wm.m = m;
        wm.contacts = static_cast<int>(plant.contacts().size());
        wm.tip_true = wm.m.frames.empty() ? Eigen::Vector3d(Eigen::Vector3d::Constant(NAN))
                                          : Eigen::Vector3d(wm.m.frames.back().translation());
        out_h.sequence += 1;
        out_h.capture_ns = now;
        out_h.send_ns = MonotonicNs();
        EncodeMeasurement(out_h, wm, &buf);
        meas.Send(buf);
        frozen = buf;
      }
      const Measurement& m = wm.m;
      rows.push_back({since(now), plant.time() - plant_t0, out_h.sequence, applied_seq,
                      applied_rx_ns < 0 ? -1.0 : static_cast<double>(now - applied_rx_ns) * 1e-9,
                      in_safe, wm.tip_true, applied, m.chamber_pressures});
      next_pub += period_ns;
      if (next_pub <= now) {
        const std::int64_t behind = (now - next_pub) / period_ns + 1;
        publish_misses += static_cast<long>(behind);
        next_pub += behind * period_ns;
      }
    }
  }

  // The log and the meta, flushed on every way out of the loop.
  std::string csv = "t_s,plant_time_s,meas_seq,cmd_seq,cmd_age_s,safe,tip_x_m,tip_y_m,tip_z_m";
  for (int i = 0; i < nc; ++i) csv += fmt::format(",p_applied{}_Pa", i);
  for (int i = 0; i < nc; ++i) csv += fmt::format(",p_meas{}_Pa", i);
  csv += "\n";
  for (const auto& r : rows) {
    csv += fmt::format("{:.6f},{:.6f},{},{},{:.6f},{},{},{},{}", r.t_s, r.plant_time_s,
                       r.meas_seq, r.cmd_seq, r.cmd_age_s, r.safe ? 1 : 0, r.tip.x(), r.tip.y(),
                       r.tip.z());
    for (int i = 0; i < nc; ++i) csv += fmt::format(",{}", r.applied[i]);
    for (int i = 0; i < nc; ++i)
      csv += fmt::format(",{}", i < r.measured.size() ? r.measured[i] : NAN);
    csv += "\n";
  }
  WriteFileAtomic(fs::path(o.out) / "plant_log.csv", csv);
  const WireCounters& k = rx.counters();
  const SendCounters& s = meas.counters();
  const nlohmann::json meta = {
      {"measurements_endpoint", meas.endpoint()},
      {"commands_endpoint", cmds.endpoint()},
      {"plant", plant.name()},
      {"plant_status", status},
      {"sensor_rate_hz", o.sensor_rate_hz},
      {"command_timeout_s", o.command_timeout_s},
      {"safe_pressures_pa", std::vector<double>(safe.data(), safe.data() + nc)},
      {"p_max_Pa", c.p_max_pa},
      {"wall_time_s", since(MonotonicNs())},
      {"measurements_published", out_h.sequence},
      {"publish_misses", publish_misses},
      {"plant_steps", integrations},
      {"commands",
       {{"received", k.received}, {"accepted", k.accepted}, {"stale", k.stale},
        {"gaps", k.gaps}, {"bad_checksum", k.bad_checksum}, {"bad_version", k.bad_version},
        {"bad_magic", k.bad_magic}, {"bad_length", k.bad_length}, {"bad_type", k.bad_type},
        {"too_short", k.too_short}, {"wrong_type", k.wrong_type}, {"sessions", k.sessions},
        {"invalid", invalid}, {"hold_flags", hold_flags}}},
      {"measurements_sent",
       {{"sent", s.sent}, {"dropped", s.dropped}, {"duplicated", s.duplicated},
        {"corrupted", s.corrupted}, {"delayed", s.delayed}}},
      {"watchdog_trips", trips},
      {"stopped_by", StopRequested().load() ? "signal" : "duration"},
      {"build", BuildInfo()}};
  WriteFileAtomic(fs::path(o.out) / "plant_meta.json", FormatJson(meta));
  if (!o.quiet)
    fmt::print(stderr,
               "softmpc plant-server: {} measurements, commands accepted {} refused {} "
               "(gaps {}), watchdog trips {}; wrote {}\n",
               out_h.sequence, k.accepted, k.refused(), k.gaps, trips.size(), o.out);
  return status == "ok" ? 0 : 3;
}

}  // namespace softmpc::realtime
