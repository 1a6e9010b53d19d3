#include "closed_loop.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "controllers/ik.h"
#include "model/actuation.h"
#include "model/dynamics.h"
#include "model/kinematics.h"
#include "model/statics.h"

#ifdef SOFTMPC_TEST_WITH_CVODE
#include "plants/cvode_plant.h"
#include "plants/estimator.h"
#endif

namespace softmpc::testing {

bool HaveCvodePlant() {
#ifdef SOFTMPC_TEST_WITH_CVODE
  return true;
#else
  return false;
#endif
}

std::unique_ptr<Plant> MakeTestPlant(const ArmModel& model, const PlantSpec& spec) {
  if (spec.fail_at_s >= 0) return std::make_unique<Rk4Plant>(model, spec);
#ifdef SOFTMPC_TEST_WITH_CVODE
  CvodePlantOptions o;
  o.sensor.position_noise_m = spec.position_noise_m;
  o.sensor.pressure_noise_pa = spec.pressure_noise_pa;
  o.sensor.rotation_noise_rad = spec.rotation_noise_rad;
  // CvodePlant needs τ > 0: 1 ms stands for ideal valves.
  o.valves.tau_s = spec.tau_s > 0 ? spec.tau_s : 1e-3;
  o.valves.dead_time_s = spec.dead_time_s;
  return std::make_unique<CvodePlant>(model, o);
#else
  return std::make_unique<Rk4Plant>(model, spec);
#endif
}

Rk4Plant::Rk4Plant(const ArmModel& model, const PlantSpec& spec, double step_s)
    : model_(model), data_(model.MakeData()), spec_(spec), step_s_(step_s) {
  const int nq = model.nq(), nc = model.num_chambers();
  y_.setZero(2 * nq + nc);
  u_.setZero(model.nu());
  ddq_.setZero(nq);
  history_.push_back({-1e9, Eigen::VectorXd::Zero(nc)});
}

PlantState Rk4Plant::RestState(const Eigen::Ref<const Eigen::VectorXd>& q,
                               const Eigen::Ref<const Eigen::VectorXd>& p) const {
  PlantState s;
  s.plant = "rk4";
  s.values.setZero(y_.size());
  s.values.head(model_.nq()) = q;
  s.values.tail(model_.num_chambers()) = p;
  return s;
}

void Rk4Plant::Reset(const PlantState& initial) {
  y_ = initial.values;
  time_ = initial.time_s;
  history_.assign(1, {-1e9, y_.tail(model_.num_chambers())});
}

PlantState Rk4Plant::state() const {
  PlantState s;
  s.plant = "rk4";
  s.time_s = time_;
  s.values = y_;
  return s;
}

void Rk4Plant::Derivative(const Eigen::VectorXd& y, const Eigen::VectorXd& command,
                          Eigen::VectorXd* dy) {
  const int nq = model_.nq(), nc = model_.num_chambers();
  const auto q = y.head(nq), dq = y.segment(nq, nq);
  const Eigen::VectorXd p = y.tail(nc);
  ChamberToPseudo(model_, p, u_);
  Dynamics(model_, data_, q, dq);
  ForwardDynamics(model_, data_, q, dq, u_, empty_, ddq_);
  dy->resize(y.size());
  dy->head(nq) = dq;
  dy->segment(nq, nq) = ddq_;
  if (spec_.tau_s > 0) dy->tail(nc) = (command - p) / spec_.tau_s;
  else dy->tail(nc).setZero();
}

StepStatus Rk4Plant::Step(double dt, const Eigen::Ref<const Eigen::VectorXd>& cmd) {
  if (!cmd.allFinite()) return StepStatus::kCommandRejected;
  if (spec_.fail_at_s >= 0 && time_ >= spec_.fail_at_s - 1e-12) return StepStatus::kIntegratorFailure;
  const int nc = model_.num_chambers();
  history_.push_back({time_, cmd.cwiseMax(0.0).cwiseMin(model_.p_max())});
  const int n = std::max(1, static_cast<int>(std::ceil(dt / step_s_ - 1e-9)));
  const double h = dt / n;
  Eigen::VectorXd k1, k2, k3, k4;
  for (int i = 0; i < n; ++i) {
    // Delayed command, held over the substep (dead time sampled at the substep start).
    const double t_del = time_ - spec_.dead_time_s + 1e-12;
    Eigen::VectorXd c = history_.front().second;
    for (const auto& [t, v] : history_)
      if (t <= t_del) c = v;
    if (spec_.tau_s <= 0) y_.tail(nc) = c;
    Derivative(y_, c, &k1);
    Derivative(y_ + 0.5 * h * k1, c, &k2);
    Derivative(y_ + 0.5 * h * k2, c, &k3);
    Derivative(y_ + h * k3, c, &k4);
    y_ += h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
    time_ += h;
  }
  while (history_.size() > 2 && history_[1].first <= time_ - spec_.dead_time_s - 1.0)
    history_.erase(history_.begin());
  return y_.allFinite() ? StepStatus::kOk : StepStatus::kIntegratorFailure;
}

const Measurement& Rk4Plant::Measure() {
  const int nq = model_.nq();
  measurement_.time_s = time_;
  measurement_.q_true = y_.head(nq);
  measurement_.dq_true = y_.segment(nq, nq);
  measurement_.chamber_pressures = y_.tail(model_.num_chambers());
  return measurement_;
}

std::function<Eigen::Vector3d(double)> Circle(double period_s, double radius, double z) {
  return [=](double t) {
    const double a = 2 * M_PI * t / period_s;
    return Eigen::Vector3d(radius * std::cos(a), radius * std::sin(a), z);
  };
}

std::function<Eigen::Vector3d(double)> Square(double period_s, double side, double z) {
  return [=](double t) {
    const double h = side / 2;
    const Eigen::Vector2d corners[4] = {{h, h}, {-h, h}, {-h, -h}, {h, -h}};
    const double u = std::fmod(std::max(0.0, t), period_s) / (period_s / 4);
    const int i = static_cast<int>(u) % 4;
    const Eigen::Vector2d p = corners[i] + (u - std::floor(u)) * (corners[(i + 1) % 4] - corners[i]);
    return Eigen::Vector3d(p.x(), p.y(), z);
  };
}

double LoopResult::p50_solve_s() const {
  if (solve_times_s.empty()) return 0;
  std::vector<double> s = solve_times_s;
  std::nth_element(s.begin(), s.begin() + s.size() / 2, s.end());
  return s[s.size() / 2];
}
double LoopResult::max_solve_s() const {
  return solve_times_s.empty() ? 0 : *std::max_element(solve_times_s.begin(), solve_times_s.end());
}

LoopResult RunLoop(Controller& controller, const ArmModel& controller_model,
                   const LoopOptions& options) {
  const ArmModel& model = options.plant_arm ? *options.plant_arm : controller_model;
  auto plant = MakeTestPlant(model, options.plant);
  ArmData data = model.MakeData();
  const int nq = model.nq(), nc = model.num_chambers();
  Eigen::VectorXd q0 = Eigen::VectorXd::Zero(nq), p0 = Eigen::VectorXd::Zero(nc);
  if (options.start_on_reference) {
    IkOptions ik;
    ik.max_iterations = 200;
    SolveIk(model, data, options.reference(0.0), ik, q0);
    Eigen::VectorXd u0(model.nu());
    StaticPseudoPressure(model, data, q0, u0);
    PseudoToChamber(model, u0, p0);
  }
  plant->Reset(plant->RestState(q0, p0));
  if (options.tip_force.squaredNorm() > 0 && !plant->SetTipForce(options.tip_force))
    throw std::runtime_error("the test plant does not take a tip force");
  const double T = controller.period();
  const int N = std::max(controller.preview_steps(), 1);
  const int steps = static_cast<int>(std::round(options.duration_s / T));
  LoopResult result;
  double sq = 0;
  int count = 0;
  Eigen::VectorXd u_prev;
  Observation obs;
#ifdef SOFTMPC_TEST_WITH_CVODE
  StateEstimator estimator(model);
#else
  if (options.estimator) throw std::runtime_error("the estimator needs the CvodePlant");
#endif
  ReferencePreview preview;
  double tip_path = 0, ref_path = 0;
  for (int k = 0; k <= steps; ++k) {
    const Measurement& m = plant->Measure();
    const double t = k * T;
    obs.time_s = t;
    obs.q = m.q_true;
    obs.dq = m.dq_true;
    obs.chamber_pressures = m.chamber_pressures;
    obs.tip = m.frames.empty() ? Eigen::Vector3d(Eigen::Vector3d::Constant(NAN))
                               : Eigen::Vector3d(m.frames.back().translation());
    Kinematics(model, data, m.q_true);  // the metrics use the true tip
    const Eigen::Vector3d tip = data.tip;
    result.tips.push_back(tip);
    const double err = (tip - options.reference(t)).norm();
    if (t >= options.metrics_from_s - 1e-9) {
      if (count > 0) {
        tip_path += (tip - result.tips[result.tips.size() - 2]).norm();
        ref_path += (options.reference(t) - options.reference(t - T)).norm();
      }
      sq += err * err;
      ++count;
      result.max_error_m = std::max(result.max_error_m, err);
    }
    result.final_error_m = err;
    for (const auto& o : options.obstacles)
      result.min_obstacle_distance_m = std::min(result.min_obstacle_distance_m, (tip - o).norm());
    if (k == steps) break;
#ifdef SOFTMPC_TEST_WITH_CVODE
    if (options.estimator) {
      estimator.Update(m);
      obs.q = estimator.q();
      obs.dq = estimator.dq();
    }
#endif
    if (k == 0) {
      controller.Reset(obs);
      u_prev.resize(model.nu());
      ChamberToPseudo(model, obs.chamber_pressures, u_prev);
    }
    preview.points.clear();
    for (int j = 0; j <= N; ++j) preview.points.push_back(options.reference(t + j * T));
    if (options.corrupt) options.corrupt(k, &obs);
    const Command& cmd = controller.Compute(obs, preview);
    result.solve_times_s.push_back(controller.stats().solve_time_s);
    if (options.check) options.check(k, controller, obs, cmd);
    bool ok = cmd.pseudo_pressures.allFinite() && cmd.chamber_pressures.allFinite() &&
              cmd.chamber_pressures.size() == nc;
    // The command's hexagons are the controller's (its own chamber directions).
    if (ok) ok = HexagonLoad(controller_model, cmd.pseudo_pressures) <= 1.0 + 1e-9;
    if (ok) ok = cmd.chamber_pressures.minCoeff() >= 0 && cmd.chamber_pressures.maxCoeff() <= model.p_max();
    if (ok && options.du_max_pa > 0)
      ok = (cmd.pseudo_pressures - u_prev).cwiseAbs().maxCoeff() <= options.du_max_pa * (1 + 1e-9);
    if (!ok) ++result.inadmissible_commands;
    u_prev = cmd.pseudo_pressures;
    // A plant that refused the command or failed to integrate ends the run with an exception
    // (a failed test, an aborted benchmark), not as a run that silently held its last state.
    const StepStatus status = plant->Step(T, cmd.chamber_pressures);
    if (status != StepStatus::kOk)
      throw std::runtime_error("RunLoop: plant step " + std::to_string(k) + " returned status " +
                               std::to_string(static_cast<int>(status)));
    // Between steps, as the runner does: the controller prepares the next one.
    if (options.prepare && k + 1 < steps) {
      preview.points.clear();
      for (int j = 0; j <= N; ++j) preview.points.push_back(options.reference(t + (j + 1) * T));
      controller.Prepare(preview);
    }
    result.prepare_times_s.push_back(options.prepare ? controller.stats().prepare_time_s : 0.0);
  }
  result.steps = steps;
  result.rmse_m = count ? std::sqrt(sq / count) : 0;
  result.path_ratio = ref_path > 1e-6 ? tip_path / ref_path : NAN;
  result.fallbacks = controller.stats().fallback_count;
  return result;
}

}  // namespace softmpc::testing
