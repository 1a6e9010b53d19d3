#include "experiments/runner.h"

#include "experiments/cancellation.h"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>

#include "experiments/faults.h"
#include "model/arm_model.h"

namespace softmpc {

const Observation& TruthEstimator::Update(const Measurement& m) {
  obs_.time_s = m.time_s;
  obs_.q = m.q_true;
  obs_.dq = m.dq_true;
  obs_.chamber_pressures = m.chamber_pressures;
  obs_.tip = MeasuredTip(m);
  return obs_;
}

namespace {

// Integrates the plant over [t0, t1) with steps of at most max_step; returns false on an
// integrator failure. Tracks the largest number of simultaneous contacts.
bool Integrate(Plant& plant, double t0, double t1, double max_step, const Eigen::VectorXd& command,
               int* max_contacts, std::string* failure) {
  const double span = t1 - t0;
  if (span <= 0) return true;
  const double steps = std::ceil(span / max_step - 1e-6);
  const std::int64_t n = steps < 1 ? 1 : static_cast<std::int64_t>(std::min(steps, 9e15));
  const double h = span / static_cast<double>(n);
  for (std::int64_t i = 0; i < n; ++i) {
    const StepStatus st = plant.Step(h, command);
    *max_contacts = std::max(*max_contacts, static_cast<int>(plant.contacts().size()));
    if (st == StepStatus::kIntegratorFailure) {
      *failure = ToString(st);
      return false;
    }
  }
  return true;
}

bool Valid(const Eigen::VectorXd& p, int size) { return p.size() == size && p.allFinite(); }

}  // namespace

RunResult RunClosedLoop(const Scenario& scenario, RunComponents& c) {
  if (!c.plant || !c.controller || !c.estimator)
    throw std::invalid_argument("RunClosedLoop: missing component");
  Plant& plant = *c.plant;
  Controller& controller = *c.controller;
  Estimator& estimator = *c.estimator;
  const Reference reference(scenario.reference);
  const double T = scenario.control_period_s();
  const std::int64_t steps = scenario.control_steps();
  const int nc = 3 * plant.num_segments();

  plant.Reset(c.initial);
  Eigen::VectorXd held =
      c.initial_command.size() == nc ? c.initial_command : Eigen::VectorXd::Zero(nc);
  const double t_origin = plant.time();

  for (std::size_t i = 0; i < scenario.faults.size(); ++i) {
    if (scenario.faults[i].chamber >= nc) {
      throw ConfigError(scenario.source, fmt::format("faults[{}].chamber", i),
                        fmt::format("chamber {} does not exist (the arm has {} chambers)",
                                    scenario.faults[i].chamber, nc));
    }
  }
  FaultInjector faults(scenario.faults);
  Observation stale;    // the estimate held by a stale_estimator fault
  Observation guarded;  // the estimate with a tip the monitor rejected

  RunResult result;
  if (c.monitor) {
    result.detections.reserve(static_cast<std::size_t>(std::min<std::int64_t>(steps, 1 << 20)));
    result.detection_chambers.reserve(result.detections.capacity());
  }
  RunLog& log = result.log;
  log.num_chambers = nc;
  log.rows.reserve(static_cast<std::size_t>(std::min<std::int64_t>(steps, 1 << 20)));
  ReferencePreview preview;
  preview.points.resize(controller.preview_steps() + 1);

  for (std::int64_t k = 0; k < steps; ++k) {
    ThrowIfStopRequested();  // a stop (Python's Ctrl-C) ends the run between control steps
    const double t = static_cast<double>(k) * T;
    faults.BeginStep(t);
    const Measurement& truth = plant.Measure();
    const Measurement& m = faults.Sense(truth);
    const Observation* estimate = nullptr;
    if (k == 0) {
      estimator.Reset(m);
      estimate = &estimator.Update(m);
    } else if (faults.StaleEstimate()) {
      estimate = &stale;
    } else {
      estimate = &estimator.Update(m);
    }
    if (!faults.empty() && estimate != &stale) stale = *estimate;
    std::uint32_t flags = 0;
    if (c.monitor) {
      if (k == 0) c.monitor->Reset(m, held);
      flags = c.monitor->Check(m, *estimate);
      result.detections.push_back(flags);
      result.detection_chambers.push_back(c.monitor->pressure_chambers());
      if (flags & (detection::kInvalidFrames | detection::kOutlierTip)) {
        guarded = *estimate;  // the tip the monitor does not trust is withheld
        guarded.tip.setConstant(NAN);
        estimate = &guarded;
      }
    }
    const Observation& obs = *estimate;
    if (k == 0) {
      controller.Reset(obs);
      log.nq = static_cast<int>(obs.q.size());
    }
    for (std::size_t j = 0; j < preview.points.size(); ++j)
      preview.points[j] = reference.At(t + j * T);

    LogRow row;
    row.time_s = t;
    row.ref = preview.points[0];
    row.tip = MeasuredTip(truth);
    row.q = obs.q;
    row.dq = obs.dq;
    row.p_meas = m.chamber_pressures;

    const Command& cmd = controller.Compute(obs, preview);
    const ControllerStats& stats = controller.stats();
    row.p_cmd = cmd.chamber_pressures;
    row.solve_ms = stats.solve_time_s * 1e3;
    row.status = ToString(stats.status);
    row.fallback = stats.fallback;
    result.fallback_count = stats.fallback_count;

    double delay = 0;
    if (scenario.delay.model == DelayModel::kFixed) delay = scenario.delay.fixed_s;
    if (scenario.delay.model == DelayModel::kMeasured) delay = stats.solve_time_s;
    const bool usable = Valid(cmd.chamber_pressures, nc);
    if (delay >= T) row.deadline_miss = true;

    const double t0 = t_origin + t, t1 = t_origin + static_cast<double>(k + 1) * T;
    bool ok = true;
    std::string failure;
    int contacts = 0;
    // The valves apply the held command (stuck or leaking ones their own way).
    if (!usable || row.deadline_miss) {
      ok = Integrate(plant, t0, t1, scenario.plant_step_s, faults.Apply(held), &contacts, &failure);
    } else {
      ok = Integrate(plant, t0, t0 + delay, scenario.plant_step_s, faults.Apply(held), &contacts,
                     &failure);
      held = cmd.chamber_pressures;
      if (c.monitor) c.monitor->Commanded(t0 + delay, held);
      if (ok)
        ok = Integrate(plant, t0 + delay, t1, scenario.plant_step_s, faults.Apply(held), &contacts,
                       &failure);
    }
    row.contacts = contacts;
    // Between steps: the controller prepares the next one (real-time iteration's preparation)
    // with the preview it will get.
    if (ok && k + 1 < steps) {
      for (std::size_t j = 0; j < preview.points.size(); ++j)
        preview.points[j] = reference.At(t + (j + 1) * T);
      controller.Prepare(preview);
    }
    log.rows.push_back(std::move(row));
    result.end_time_s = static_cast<double>(k + 1) * T;
    if (!ok) {
      result.plant_status = failure;
      result.end_time_s = plant.time() - t_origin;  // where the plant stopped
      break;
    }
  }
  result.fault_active_steps = faults.active_steps();
  return result;
}

}  // namespace softmpc
