#include "realtime/served_controller.h"

#include <fmt/core.h>
#include <signal.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "common/config_file.h"
#include "common/strict_reader.h"
#include "experiments/reference.h"
#include "realtime/periodic_loop.h"
#include "realtime/watchdog.h"
#include "realtime/wire.h"

namespace softmpc::realtime {

bool ServeOptions::IsValid(std::string* why) const {
  if (!(max_age_periods >= 0.5 && max_age_periods <= 100)) {
    *why = fmt::format("max_measurement_age_periods must be in [0.5, 100], got {}",
                       max_age_periods);
    return false;
  }
  if (!(startup_timeout_s > 0 && startup_timeout_s <= 3600)) {
    *why = fmt::format("startup_timeout_s must be in (0, 3600], got {}", startup_timeout_s);
    return false;
  }
  return faults.IsValid(why);
}

void ReadServeConfig(const std::string& file, ServeOptions* o) {
  StrictReader r(LoadYamlFile(file), file);
  r.Read("max_measurement_age_periods", &o->max_age_periods, Bounds{0.5, 100});
  r.Read("startup_timeout_s", &o->startup_timeout_s, Positive(3600));
  r.Finish();
}

std::atomic<bool>& StopRequested() {
  static std::atomic<bool> stop{false};
  return stop;
}

namespace {
void OnStopSignal(int) { StopRequested().store(true); }
}  // namespace

void InstallStopHandlers() {
  struct sigaction sa {};
  sa.sa_handler = OnStopSignal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: clock_nanosleep and zmq_poll return EINTR
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

double Percentile(std::vector<double>* v, double p) {
  if (v->empty()) return NAN;
  std::sort(v->begin(), v->end());
  const double at = p / 100.0 * static_cast<double>(v->size() - 1);
  const auto i = static_cast<std::size_t>(std::floor(at));
  const std::size_t j = std::min(i + 1, v->size() - 1);
  return (*v)[i] + (at - static_cast<double>(i)) * ((*v)[j] - (*v)[i]);
}

namespace {

nlohmann::json Summary(std::vector<double> v) {
  if (v.empty()) return nullptr;
  const double p50 = Percentile(&v, 50), p99 = Percentile(&v, 99);
  return {{"p50", p50}, {"p99", p99}, {"max", v.back()}, {"n", v.size()}};
}

nlohmann::json CountersJson(const WireCounters& c) {
  return {{"received", c.received},       {"accepted", c.accepted},
          {"stale", c.stale},             {"gaps", c.gaps},
          {"bad_checksum", c.bad_checksum}, {"bad_version", c.bad_version},
          {"bad_magic", c.bad_magic},     {"bad_length", c.bad_length},
          {"bad_type", c.bad_type},       {"too_short", c.too_short},
          {"wrong_type", c.wrong_type},   {"sessions", c.sessions}};
}

struct TimingRow {
  std::int64_t tick;
  double now_s, capture_s, wake_late_ms, age_ms, compute_ms, latency_ms;
  std::uint64_t meas_seq;
  bool stale;
};

}  // namespace

RunResult ServeClosedLoop(const Scenario& scenario, RunComponents& c, const ServeOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw std::invalid_argument("serve: " + why);
  if (!scenario.faults.empty())
    throw std::runtime_error(
        "serve: the scenario has faults; a served run's faults are the wire's and the plant "
        "server's (plant-server --fault, docs/realtime.md)");
  if (!c.controller || !c.estimator) throw std::invalid_argument("serve: missing component");
  Controller& controller = *c.controller;
  Estimator& estimator = *c.estimator;
  const Reference reference(scenario.reference);
  const double T = scenario.control_period_s();
  const std::int64_t period_ns = static_cast<std::int64_t>(std::llround(T * 1e9));
  const std::int64_t steps = scenario.control_steps();
  const int nc = static_cast<int>(c.initial_command.size());

  Subscriber meas(o.measurements_endpoint, false);
  Publisher cmds(o.commands_endpoint, false, o.faults);
  Receiver rx(MessageType::kMeasurement);
  std::vector<std::uint8_t> buf, out;
  buf.reserve(4096);
  out.reserve(4096);
  WireMeasurement latest, scratch;
  Header h, latest_h;

  // The first measurement starts the run.
  const std::int64_t give_up = MonotonicNs() + static_cast<std::int64_t>(o.startup_timeout_s * 1e9);
  bool have = false;
  while (!have) {
    if (StopRequested().load()) throw std::runtime_error("serve: stopped before the first measurement");
    const std::int64_t left = give_up - MonotonicNs();
    if (left <= 0)
      throw std::runtime_error(fmt::format(
          "serve: no measurement from {} within {} s (is the plant server running?)",
          o.measurements_endpoint, o.startup_timeout_s));
    if (meas.Receive(&buf, std::min<std::int64_t>(left, 100'000'000)) &&
        rx.Accept(buf.data(), buf.size(), &h, &scratch) == DecodeStatus::kOk) {
      std::swap(latest, scratch);
      latest_h = h;
      have = true;
    }
  }
  if (latest.m.chamber_pressures.size() != nc)
    throw std::runtime_error(fmt::format(
        "serve: the plant server measures {} chambers, the scenario's arm has {}",
        latest.m.chamber_pressures.size(), nc));

  if (!o.quiet)
    fmt::print(stderr, "softmpc serve: running at {} Hz against {} (first measurement seq {})\n",
               1.0 / T, o.measurements_endpoint, latest_h.sequence);
  RunResult result;
  RunLog& log = result.log;
  log.num_chambers = nc;
  log.rows.reserve(static_cast<std::size_t>(std::min<std::int64_t>(steps, 1 << 20)));
  std::vector<TimingRow> timing;
  timing.reserve(log.rows.capacity());
  ReferencePreview preview;
  preview.points.resize(controller.preview_steps() + 1);

  estimator.Reset(latest.m);
  Observation obs = estimator.Update(latest.m);
  controller.Reset(obs);
  log.nq = static_cast<int>(obs.q.size());
  Eigen::VectorXd held = c.initial_command;
  WireCommand wc;
  wc.chamber_pressures.resize(nc);
  Header out_h;
  out_h.session = NewSession();
  out_h.type = MessageType::kCommand;

  Watchdog watchdog(static_cast<std::int64_t>(o.max_age_periods * static_cast<double>(period_ns)));
  watchdog.Feed(latest_h.capture_ns);
  PeriodicLoop loop(period_ns);
  const std::int64_t start = MonotonicNs();
  loop.Start(start);
  bool fresh = true;
  long stale_steps = 0, invalid_commands = 0, prev_misses = 0;
  std::int64_t tick = 0, late = 0;
  std::vector<double> lates, latencies, computes, ages;
  lates.reserve(timing.capacity());
  latencies.reserve(timing.capacity());
  computes.reserve(timing.capacity());
  ages.reserve(timing.capacity());
  std::string end = "ok";

  while (tick < steps) {
    while (meas.Receive(&buf, 0)) {
      if (rx.Accept(buf.data(), buf.size(), &h, &scratch) == DecodeStatus::kOk) {
        std::swap(latest, scratch);
        latest_h = h;
        watchdog.Feed(h.capture_ns);
        fresh = true;
      }
    }
    const std::int64_t now = MonotonicNs();
    const bool stale = watchdog.Check(now);
    const double t = static_cast<double>(tick) * T;
    for (std::size_t j = 0; j < preview.points.size(); ++j)
      preview.points[j] = reference.At(t + j * T);

    LogRow row;
    row.time_s = t;
    row.ref = preview.points[0];
    row.tip = latest.tip_true.allFinite() ? latest.tip_true : MeasuredTip(latest.m);
    row.contacts = latest.contacts;
    row.p_meas = latest.m.chamber_pressures;
    double compute_ms = 0;
    if (!stale) {
      if (fresh) obs = estimator.Update(latest.m);
      fresh = false;
      const std::int64_t c0 = MonotonicNs();
      const Command& cmd = controller.Compute(obs, preview);
      compute_ms = static_cast<double>(MonotonicNs() - c0) * 1e-6;
      const ControllerStats& stats = controller.stats();
      row.solve_ms = stats.solve_time_s * 1e3;
      row.status = ToString(stats.status);
      row.fallback = stats.fallback;
      result.fallback_count = stats.fallback_count;
      if (cmd.chamber_pressures.size() == nc && cmd.chamber_pressures.allFinite()) {
        held = cmd.chamber_pressures;
      } else {
        ++invalid_commands;  // never sent: the previous command is held
      }
      wc.flags = 0;
    } else {
      ++stale_steps;
      row.fallback = true;  // the watchdog's hold
      wc.flags = kCommandHold;
    }
    row.q = obs.q;
    row.dq = obs.dq;
    row.p_cmd = held;
    wc.measurement_seq = latest_h.sequence;
    wc.chamber_pressures = held;
    out_h.sequence += 1;
    out_h.capture_ns = latest_h.capture_ns;
    out_h.send_ns = MonotonicNs();
    EncodeCommand(out_h, wc, &out);
    cmds.Send(out);
    row.deadline_miss = loop.misses() > prev_misses;
    prev_misses = loop.misses();
    log.rows.push_back(std::move(row));

    const double latency_ms = static_cast<double>(out_h.send_ns - latest_h.capture_ns) * 1e-6;
    const double age_ms = static_cast<double>(now - latest_h.capture_ns) * 1e-6;
    timing.push_back({tick, static_cast<double>(now - start) * 1e-9,
                      static_cast<double>(latest_h.capture_ns - start) * 1e-9,
                      static_cast<double>(late) * 1e-6, age_ms, compute_ms, latency_ms,
                      latest_h.sequence, stale});
    if (tick > 0) lates.push_back(static_cast<double>(late) * 1e-6);
    ages.push_back(age_ms);
    if (!stale) {
      latencies.push_back(latency_ms);
      computes.push_back(compute_ms);
    }
    if (!stale && tick + 1 < steps) {
      for (std::size_t j = 0; j < preview.points.size(); ++j)
        preview.points[j] = reference.At(t + (j + 1) * T);
      controller.Prepare(preview);
    }
    result.end_time_s = t + T;
    std::int64_t next = -1;
    while (next < 0 && !StopRequested().load()) {
      next = loop.WaitNext(&late);
      cmds.Flush();
    }
    if (StopRequested().load()) {
      end = "interrupted by a signal";
      break;
    }
    tick = next;
  }
  result.plant_status = end;
  // Run to its end on the clock: deadlines missed at the very end (skipped ticks) do not make
  // it a short run; they are counted as misses.
  if (end == "ok") result.end_time_s = static_cast<double>(steps) * T;

  std::string csv =
      "tick,now_s,capture_s,wake_late_ms,meas_age_ms,compute_ms,latency_ms,meas_seq,stale\n";
  for (const auto& r : timing)
    csv += fmt::format("{},{:.6f},{:.6f},{:.4f},{:.4f},{:.4f},{:.4f},{},{}\n", r.tick, r.now_s,
                       r.capture_s, r.wake_late_ms, r.age_ms, r.compute_ms, r.latency_ms,
                       r.meas_seq, r.stale ? 1 : 0);
  result.extra_files.emplace_back("timing.csv", std::move(csv));
  const SendCounters& sc = cmds.counters();
  result.extra_meta["served"] = {
      {"measurements_endpoint", o.measurements_endpoint},
      {"commands_endpoint", o.commands_endpoint},
      {"period_s", T},
      {"max_measurement_age_s", o.max_age_periods * T},
      {"steps", log.rows.size()},
      {"deadline_misses", loop.misses()},
      {"stale_steps", stale_steps},
      {"watchdog_trips", watchdog.trips()},
      {"invalid_commands", invalid_commands},
      {"measurements", CountersJson(rx.counters())},
      {"commands_sent",
       {{"sent", sc.sent}, {"dropped", sc.dropped}, {"duplicated", sc.duplicated},
        {"corrupted", sc.corrupted}, {"delayed", sc.delayed}, {"send_failed", sc.send_failed}}},
      {"wake_late_ms", Summary(lates)},
      {"measurement_age_ms", Summary(ages)},
      {"compute_ms", Summary(computes)},
      {"latency_ms", Summary(latencies)},
      {"wall_time_s", static_cast<double>(MonotonicNs() - start) * 1e-9}};
  if (!o.quiet)
    fmt::print(stderr,
               "softmpc serve: {} steps, {} deadline misses, {} stale (watchdog trips {}), "
               "measurements accepted {} refused {} gaps {}\n",
               log.rows.size(), loop.misses(), stale_steps, watchdog.trips(),
               rx.counters().accepted, rx.counters().refused(), rx.counters().gaps);
  return result;
}

}  // namespace softmpc::realtime
