#include "controllers/mpc_controller.h"

#include <chrono>
#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <stdexcept>

#include "model/actuation.h"
#include "model/dynamics.h"
#include "model/kinematics.h"

namespace softmpc {
namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

bool Accepted(SolveStatus s) { return s == SolveStatus::kSolved || s == SolveStatus::kAcceptable; }

}  // namespace

namespace {

// The arm the controller predicts with: the given one, its actuation gains times
// model_actuation_scale when that is not 1.
ArmModel PredictionArm(const ArmModel& given, const MpcOptions& options) {
  if (options.model_actuation_scale == 1.0) return given;
  ArmParams p = given.params();
  for (SegmentParams& s : p.segments) s.actuation_gain_nm_per_pa *= options.model_actuation_scale;
  return ArmModel::FromParams(p, "<the controller's arm, its actuation gains scaled>");
}

}  // namespace

MpcController::MpcController(const ArmModel& given_model, const MpcOptions& options)
    : model_(PredictionArm(given_model, options)),
      options_(options),
      data_(model_.MakeData()),
      lin_ws_(model_, LinearModelOptions{options.pressure_states, options.pressure_tau_s,
                                        options.linearize_gravity, options.gravity_fd_step_rad,
                                        options.disturbance.enabled, options.affine_term,
                                        options.residual}),
      // With rate_from nominal the sent command moves by the nominal's Δu and the two tube
      // corrections at most; the limiter holds it to that.
      limiter_(model_,
               options.constraints.du_max_pa +
                   (options.constraints.rate_from == "nominal" && options.tube.enabled
                        ? 2 * options.tube.max_correction_pa
                        : 0.0),
               options.constraints.pressure_limits == "box" ? options.constraints.pressure_box_pa
                                                            : 0.0,
               options.constraints.saturation == "radial" ? CommandLimiter::Saturation::kRadial
                                                          : CommandLimiter::Saturation::kLine),
      dare_(options.tube.dare),
      tip_data_(model_.MakeData()) {
  const ArmModel& model = model_;
  std::string why;
  if (!options.IsValid(model, &why)) throw std::invalid_argument("MpcOptions: " + why);
  lin_ws_.Allocate(&lm_);
  lin_ws_.Allocate(&lm_a_);
  lin_ws_.Allocate(&lm_b_);
  lin_ws_.Allocate(&lm_c_);
  const int nq = model.nq(), nu = model.nu();
  dims_.horizon = options.horizon;
  dims_.nq = nq;
  dims_.nu = nu;
  dims_.nx = lin_ws_.nx();
  ocp_ = std::make_unique<Ocp>(dims_);
  const auto& w = options.weights;
  if (options.joint_space) {
    joint_term_ = ocp_->Add(std::make_unique<JointTrackingTerm>(
        Eigen::VectorXd::Constant(nq, w.joint), Eigen::VectorXd::Constant(nq, w.joint_terminal)));
  } else {
    tip_term_ = ocp_->Add(std::make_unique<TipTrackingTerm>(
        model, Eigen::Vector3d::Constant(w.tip), Eigen::Vector3d::Constant(w.tip_terminal)));
    tip_term_->set_second_order(options.solver_type != "ipopt" && options.sqp.tip_second_order);
  }
  if (w.dq > 0)
    ocp_->Add(std::make_unique<VelocityRegularizationTerm>(Eigen::VectorXd::Constant(nq, w.dq)));
  if (w.u > 0)
    ocp_->Add(std::make_unique<InputRegularizationTerm>(Eigen::VectorXd::Constant(nu, w.u)));
  if (w.du > 0) ocp_->Add(std::make_unique<InputRateTerm>(Eigen::VectorXd::Constant(nu, w.du)));
  if (w.initial_q > 0 || w.initial_dq > 0 || (options.pressure_states && w.initial_pressure > 0)) {
    Eigen::VectorXd wi(lin_ws_.nx());
    for (int i = 0; i < wi.size(); ++i)
      wi[i] = i < nq ? w.initial_q : (i < 2 * nq ? w.initial_dq : w.initial_pressure);
    initial_term_ = ocp_->Add(std::make_unique<InitialStateTerm>(wi));
  }
  if (options.obstacle_penalty) {
    obstacle_term_ = ocp_->Add(std::make_unique<ObstacleTerm>(
        model, options.obstacles.weight, options.obstacles.sharpness, options.obstacles.terminal));
    obstacle_term_->centers() = options.obstacles.centers;
  }
  for (int k = 0; k <= options.horizon; ++k)
    for (int i = 2 * nq; i < dims_.nx; ++i)
      ocp_->variable_scale[dims_.x_offset(k) + i] = options.solver.input_scale_pa;
  for (int k = 0; k < options.horizon; ++k)
    for (int i = 0; i < nu; ++i) ocp_->variable_scale[dims_.u_offset(k) + i] = options.solver.input_scale_pa;
  constraints_ = std::make_unique<MpcConstraintBuilder>(model, dims_, options.constraints);
  if (options.solver_type == "ipopt") {
    set_solver(std::make_unique<IpoptSolver>(options.solver));
  } else {
    SqpOptions sqp = options.sqp;
    sqp.type = options.solver_type;
    set_solver(std::make_unique<SqpSolver>(sqp));
  }

  const int nx = dims_.nx;
  Qk_ = Eigen::MatrixXd::Zero(nx, nx);
  for (int i = 0; i < nx; ++i)
    Qk_(i, i) = i < nq ? options.tube.weight_q
                       : (i < 2 * nq ? options.tube.weight_dq : options.tube.weight_pressure);
  Rk_ = Eigen::MatrixXd::Identity(nu, nu) * options.tube.weight_u;
  K_ = Eigen::MatrixXd::Zero(nu, nx);
  P_ = Eigen::MatrixXd::Zero(nx, nx);
  x_meas_.setZero(nx);
  dx_.setZero(nx);
  u_prev_.setZero(nu);
  u_rate_.setZero(nu);
  u_cand_.setZero(nu);
  u_nominal_.setZero(nu);
  q_ik_.setZero(nq);
  plan_u_.setZero(nu, options.horizon);
  // Input delay d = m·T + r.
  delay_steps_ = static_cast<int>(std::floor(options.input_delay_s / options.period_s + 1e-9));
  delay_fraction_s_ = options.input_delay_s - delay_steps_ * options.period_s;
  if (delay_fraction_s_ < 1e-9) delay_fraction_s_ = 0;
  past_.setZero(nu, delay_steps_ + 2);
  Ed_.setZero(nx, options.disturbance.enabled ? nq : 0);
  wd_offset_.setZero(nx);
  input_term_.setZero(nx);
  measured_input_ = options.disturbance.input == "measured" && !options.pressure_states;
  prev_Ad_.setZero(nx, nx);
  prev_Bd_.setZero(nx, nu);
  prev_Ed_.setZero(nx, options.disturbance.enabled ? nq : 0);
  prev_wd_.setZero(nx);
  prev_u_meas_.setZero(nu);
  u_meas_.setZero(nu);
  u_avg_.setZero(nu);
  p_meas_.setZero(model.num_chambers());
  if (options.disturbance.enabled) {
    // Process noise per step of its own period, scaled to this one: the random walks spread as
    // fast per second at any rate (per step as given, 100 Hz moved d̂ 2.6× faster per second than
    // 15 Hz and made robust_mpc wander around the circle on Bullet).
    DisturbanceOptions d = options.disturbance;
    if (d.process_noise_period_s > 0) {
      const double s = std::sqrt(options.period_s / d.process_noise_period_s);
      d.process_q_rad *= s;
      d.process_dq_radps *= s;
      d.process_pressure_pa *= s;
      d.process_force_nm *= s;
      d.process_gain *= s;
    }
    disturbance_ = std::make_unique<DisturbanceEstimator>(nx, nq, nu, d);
  }
  G_.setZero(nx, disturbance_ ? disturbance_->num_parameters() : 0);
  tip_offset_enabled_ = options.disturbance.enabled && options.disturbance.tip_offset;
  tip_offset_alpha_ =
      1.0 - std::exp(-options.period_s / options.disturbance.tip_offset_time_constant_s);
  shifted_ref_.points.reserve(options.horizon + 1);
  EdA_.setZero(nx, nu);
  gain_diag_.setOnes(nu);
  lin_ws_.Allocate(&lm_ocp_);
  if (delay_fraction_s_ > 0) {  // else empty: no fractional-delay term (MpcConstraintBuilder)
    B1_ocp_.setZero(nx, nu);
    Bsum_ocp_.setZero(nx, nu);
  }
  if (options.tube.enabled && options.tube.lag_check.enabled && !options.pressure_states) {
    // The valves the prediction leaves out: the arm file's, averaged over the chambers.
    const double tau = ValveLag(model);
    if (tau > 0)
      lag_check_ = std::make_unique<TubeLagCheck>(nx, nu, options.period_s, tau,
                                                  ValveInputDelay(model, true),
                                                  options.tube.lag_check);
  }
  command_.pseudo_pressures.setZero(nu);
  command_.chamber_pressures.setZero(model.num_chambers());
  x_pred_.setZero(nx);
  prepare_observation_.tip.setConstant(NAN);  // Prepare: no tip measurement (offset held)
  set_obstacles(options.obstacles.centers);
}

MpcController::~MpcController() = default;

void MpcController::set_solver(std::unique_ptr<OcpSolver> solver) {
  solver_ = std::move(solver);
  sqp_ = dynamic_cast<SqpSolver*>(solver_.get());
  prepared_ = can_prepare_ = false;
}

void MpcController::set_obstacles(const std::vector<Eigen::Vector3d>& centers) {
  if (options_.obstacles.radii.size() != centers.size()) options_.obstacles.radii.clear();
  options_.obstacles.centers = centers;
  if (obstacle_term_) obstacle_term_->centers() = centers;
  auto radius_of = [&](std::size_t i) {
    return options_.obstacles.radii.empty() ? options_.obstacles.radius : options_.obstacles.radii[i];
  };
  detour_spheres_.clear();
  if (obstacle_term_ && options_.obstacles.detour) {
    // Inflated by the tip's radius and the margin: the tip's centre is led around at that distance.
    const double tip_radius = model_.section_radius(model_.num_sections() - 1);
    for (std::size_t i = 0; i < centers.size(); ++i)
      detour_spheres_.push_back(
          {centers[i], radius_of(i) + tip_radius + options_.obstacles.detour_margin_m});
  }
  if (options_.joint_set_slack) {
    std::vector<Obstacle> spheres;
    for (std::size_t i = 0; i < centers.size(); ++i) spheres.push_back(MakeSphere(centers[i], radius_of(i)));
    set_obstacle_solids(spheres);
  }
}

void MpcController::set_obstacle_solids(const std::vector<Obstacle>& obstacles) {
  if (!options_.joint_set_slack) return;
  const int nq = model_.nq();
  const Eigen::VectorXd q_start =
      options_.soft.start_q.size() == nq ? options_.soft.start_q : Eigen::VectorXd::Zero(nq);
  const Eigen::MatrixXd targets =
      TargetConfigurations(model_, options_.soft.targets, q_start, options_.ik);
  JointSet set = FindJointSet(model_, obstacles, q_start, targets, options_.soft.finder);
  if (!set.usable())
    throw std::invalid_argument("soft_mpc: the start configuration is inside an obstacle (" +
                                set.Report() + ")");
  set_joint_set(set);
}

void MpcController::set_joint_set(const JointSet& set) {
  if (!options_.joint_set_slack) return;
  if (set.A.cols() != model_.nq() || set.A.rows() != set.b.size())
    throw std::invalid_argument("soft_mpc: joint set A must be rows × nq with b of rows entries");
  joint_set_ = set;
  constraints_->SetJointSet(set.A, set.b, options_.soft.quadratic_weight,
                            options_.soft.linear_weight, options_.soft.terminal);
}

void MpcController::Reset(const Observation& first) {
  stats_ = ControllerStats();
  have_plan_ = false;
  prepared_ = can_prepare_ = false;
  steps_since_plan_ = 0;
  have_time_ = false;
  warm_ = OcpSolution();
  solution_ = OcpSolution();
  limiter_.FromMeasured(first.chamber_pressures, u_prev_);
  u_rate_ = u_prev_;
  for (int j = 0; j < past_.cols(); ++j) past_.col(j) = u_prev_;
  q_ik_.setZero();
  if (first.q.size() == model_.nq() && first.q.allFinite()) q_ik_ = first.q;
  command_.pseudo_pressures = u_prev_;
  limiter_.ToChambers(u_prev_, command_.chamber_pressures);
  if (disturbance_) disturbance_->Reset();
  have_prev_model_ = false;
  have_tip_offset_ = false;
  tip_offset_.setZero();
  wd_offset_.setZero();
  tube_scale_ = 1.0;
}

bool MpcController::ObservationValid(const Observation& now) const {
  const int nq = model_.nq();
  if (now.q.size() != nq || now.dq.size() != nq) return false;
  if (!now.q.allFinite() || !now.dq.allFinite() || !std::isfinite(now.time_s)) return false;
  if (options_.pressure_states && (now.chamber_pressures.size() != model_.num_chambers() ||
                                   !now.chamber_pressures.allFinite()))
    return false;
  if (have_time_ && !(now.time_s > last_time_)) return false;  // stale
  return true;
}

void MpcController::Finish(const Eigen::VectorXd& candidate) {
  u_cand_ = candidate;
  stats_.saturated = limiter_.Apply(u_prev_, u_cand_);
  u_prev_ = u_cand_;
  u_rate_ = u_prev_;  // ApplyPlan sets the nominal after this when rate_from is nominal
  for (int j = static_cast<int>(past_.cols()) - 1; j > 0; --j) past_.col(j) = past_.col(j - 1);
  if (past_.cols() > 0) past_.col(0) = u_prev_;
  command_.pseudo_pressures = u_cand_;
  limiter_.ToChambers(u_cand_, command_.chamber_pressures);
}

void MpcController::Fallback(SolveStatus status) {
  stats_.status = status;
  stats_.fallback = true;
  ++stats_.fallback_count;
  ++steps_since_plan_;
  if (options_.fallback == "plan" && have_plan_ && steps_since_plan_ < options_.horizon) {
    Finish(plan_u_.col(steps_since_plan_));
  } else {
    Finish(u_prev_);
  }
}

void MpcController::WarmStart() {
  const int N = dims_.horizon, nx = dims_.nx, nu = dims_.nu, nz = dims_.num_vars();
  if (warm_.z.size() != nz || !warm_.z.allFinite() || options_.initial_guess != "shifted") {
    // Cold start (paper): states at the measurement (q̇_N = 0 anyway), inputs at u_prev (or 0,
    // as the lab's code started them).
    warm_.z.resize(nz);
    for (int k = 0; k <= N; ++k) warm_.z.segment(dims_.x_offset(k), nx) = x_meas_;
    for (int k = 0; k < N; ++k) {
      if (options_.initial_guess == "zero_input") {
        warm_.z.segment(dims_.u_offset(k), nu).setZero();
      } else {
        warm_.z.segment(dims_.u_offset(k), nu) = u_prev_;
      }
    }
    warm_.has_multipliers = false;
    return;
  }
  // Shift by one step; the last node repeats.
  for (int k = 0; k < N; ++k)
    warm_.z.segment(dims_.x_offset(k), nx) = warm_.z.segment(dims_.x_offset(k + 1), nx);
  for (int k = 0; k + 1 < N; ++k)
    warm_.z.segment(dims_.u_offset(k), nu) = warm_.z.segment(dims_.u_offset(k + 1), nu);
  warm_.z.segment(0, nx) = x_meas_;
  if (warm_.has_multipliers) {
    for (Eigen::VectorXd* v : {&warm_.z_lower_mult, &warm_.z_upper_mult}) {
      for (int k = 0; k < N; ++k)
        v->segment(dims_.x_offset(k), nx) = v->segment(dims_.x_offset(k + 1), nx);
      for (int k = 0; k + 1 < N; ++k)
        v->segment(dims_.u_offset(k), nu) = v->segment(dims_.u_offset(k + 1), nu);
    }
    for (int k = 0; k + 1 < N; ++k)
      warm_.lambda.segment(k * nx, nx) = warm_.lambda.segment((k + 1) * nx, nx);
  }
}

void MpcController::PredictDisturbance(bool model_ok) {
  if (!disturbance_) return;
  if (!model_ok) {
    disturbance_->Invalidate();
    have_prev_model_ = false;
    return;
  }
  if (measured_input_) {
    // Predicted at the next step, with the pressures measured over the period.
    prev_Ad_ = lm_.Ad;
    // The measured pressures already carry the dead time: over the period they act through
    // both pieces of the hold (B_d + B_1 with a fractional delay).
    if (delay_fraction_s_ > 0)
      prev_Bd_ = Bsum_;
    else
      prev_Bd_ = lm_.Bd;
    prev_Ed_ = Ed_;
    prev_wd_ = lm_.wd;
    prev_u_meas_ = u_meas_;
    have_prev_model_ = u_meas_valid_;
    return;
  }
  // Over the coming period the plant receives u_{k−m} (past_ column m, column 0 = the command
  // just sent) and, for the fractional delay r, u_{k−m−1} first.
  const int nq = model_.nq(), nf = options_.disturbance.has_force() ? nq : 0;
  const int ng = options_.disturbance.has_gain() ? model_.nu() : 0;
  input_term_ = lm_.wd;
  input_term_.noalias() += lm_.Bd * past_.col(delay_steps_);
  if (delay_fraction_s_ > 0) input_term_.noalias() += B1_ * past_.col(delay_steps_ + 1);
  if (nf) G_.leftCols(nf) = Ed_;
  if (ng) {
    if (options_.pressure_states) {
      G_.rightCols(ng).noalias() = EdA_ * x_meas_.segment(2 * nq, ng).asDiagonal();
    } else {
      G_.rightCols(ng).noalias() = lm_.Bd * past_.col(delay_steps_).asDiagonal();
      if (delay_fraction_s_ > 0)
        G_.rightCols(ng).noalias() += B1_ * past_.col(delay_steps_ + 1).asDiagonal();
    }
  }
  disturbance_->Predict(lm_.Ad, G_, input_term_);
}

void MpcController::UpdateDisturbance() {
  if (measured_input_) {
    // The input over the last period: the trapezoid of the pseudo-pressures measured at its
    // ends (the valves' lag and dead time are in the measurement, not in d).
    if (have_prev_model_ && u_meas_valid_) {
      input_term_ = prev_wd_;
      u_avg_ = 0.5 * (prev_u_meas_ + u_meas_);
      input_term_.noalias() += prev_Bd_ * u_avg_;
      const int nf = options_.disturbance.has_force() ? model_.nq() : 0;
      const int ng = options_.disturbance.has_gain() ? model_.nu() : 0;
      if (nf) G_.leftCols(nf) = prev_Ed_;
      if (ng) G_.rightCols(ng).noalias() = prev_Bd_ * u_avg_.asDiagonal();
      disturbance_->Predict(prev_Ad_, G_, input_term_);
    } else {
      disturbance_->Invalidate();
    }
  }
  disturbance_->Update(x_meas_);
}

// Model update at (q, q̇) (the observed state, or with the split the state the plan predicts),
// linearisation and exact ZOH discretisation (with the delay split). False: the model is not
// finite (the step falls back).
bool MpcController::UpdateModelAt(const Eigen::Ref<const Eigen::VectorXd>& q,
                                  const Eigen::Ref<const Eigen::VectorXd>& dq) {
  const auto t0 = Clock::now();
  UpdateModel(model_, data_, q, dq);
  const auto t1 = Clock::now();
  // Linearise once (with gravity's first-order term if configured), then hold over each needed
  // sample time.
  // A residual (options.residual) is expanded about the last command sent (u_prev_: what the
  // valves are driven towards over the step being predicted).
  if (options_.residual)
    Linearize(model_, data_, u_prev_, lin_ws_, &lm_c_);
  else
    Linearize(model_, data_, lin_ws_, &lm_c_);
  auto discretize = [&](double ts, LinearModel* out) {
    DiscretizeLinearized(lm_c_, ts, lin_ws_, out);
  };
  if (delay_fraction_s_ > 0) {
    // Over a step: [0, r) the older input, [r, T) the newer one (r = delay − m·T).
    const double r = delay_fraction_s_, T = options_.period_s;
    discretize(r, &lm_a_);
    discretize(T - r, &lm_b_);
    lm_.ts = T;
    lm_.Ad.noalias() = lm_b_.Ad * lm_a_.Ad;
    lm_.Bd = lm_b_.Bd;
    B1_.noalias() = lm_b_.Ad * lm_a_.Bd;
    lm_.wd = lm_b_.wd;
    lm_.wd.noalias() += lm_b_.Ad * lm_a_.wd;
    Bsum_ = lm_.Bd + B1_;
    if (disturbance_) {
      Ed_ = lm_b_.Ed;
      Ed_.noalias() += lm_b_.Ad * lm_a_.Ed;
    }
  } else {
    discretize(options_.period_s, &lm_);
    if (disturbance_) Ed_ = lm_.Ed;
  }
  if (disturbance_ && options_.pressure_states) EdA_.noalias() = Ed_ * model_.A();
  stats_.model_time_s = Seconds(t0, t1);
  stats_.discretize_time_s = Seconds(t1, Clock::now());
  return lm_.Ad.allFinite() && lm_.Bd.allFinite() && lm_.wd.allFinite() &&
         (!disturbance_ || Ed_.allFinite());
}

// The measured state x_meas (q, q̇, and the measured pressures with pressure states).
void MpcController::Measure(const Observation& now) {
  const int nq = model_.nq(), nu = dims_.nu;
  x_meas_.head(nq) = now.q;
  x_meas_.segment(nq, nq) = now.dq;
  u_meas_valid_ = now.chamber_pressures.size() == model_.num_chambers() &&
                  now.chamber_pressures.allFinite();
  if (u_meas_valid_) {
    p_meas_ = now.chamber_pressures.cwiseMax(0.0).cwiseMin(model_.p_max());
    ChamberToPseudo(model_, p_meas_, u_meas_);
  }
  if (options_.pressure_states) x_meas_.segment(2 * nq, nu) = u_meas_;
}

// The prediction model lm_ocp_: lm_ with the disturbance estimate held over the horizon;
// corrected with the measurement x_meas first if `update` (offset-free MPC).
void MpcController::HoldDisturbance(bool update) {
  const int nq = model_.nq(), nu = dims_.nu;
  lm_ocp_.Ad = lm_.Ad;
  lm_ocp_.Bd = lm_.Bd;
  lm_ocp_.wd = lm_.wd;
  lm_ocp_.ts = lm_.ts;
  if (delay_fraction_s_ > 0) {
    B1_ocp_ = B1_;
    Bsum_ocp_ = Bsum_;
  }
  if (!disturbance_) return;
  if (update) {
    UpdateDisturbance();
    if (options_.disturbance.filtered_velocity)
      x_meas_.segment(nq, nq) = disturbance_->state().segment(nq, nq);
    if (options_.disturbance.filtered_q) x_meas_.head(nq) = disturbance_->state().head(nq);
  }
  // Hold θ̂ over the horizon: d̂ in the affine term, γ̂ on the inputs (pressure states: on the
  // pressure columns of A_d, as E_d A diag(γ̂)).
  const DisturbanceOptions& dopt = options_.disturbance;
  wd_offset_.setZero();
  if (dopt.has_force()) wd_offset_.noalias() = Ed_ * disturbance_->force();
  lm_ocp_.wd += wd_offset_;
  if (dopt.has_gain()) {
    gain_diag_ = Eigen::VectorXd::Ones(nu) + disturbance_->gain();
    if (options_.pressure_states) {
      lm_ocp_.Ad.middleCols(2 * nq, nu).noalias() += EdA_ * disturbance_->gain().asDiagonal();
    } else {
      lm_ocp_.Bd = lm_.Bd * gain_diag_.asDiagonal();
      if (delay_fraction_s_ > 0) {
        B1_ocp_ = B1_ * gain_diag_.asDiagonal();
        Bsum_ocp_ = lm_ocp_.Bd + B1_ocp_;
      }
    }
  }
}

// The tracking term's reference (tip: the preview, shifted by the tip offset estimate; joint:
// the IK of each preview point). False: an empty or non-finite preview.
bool MpcController::SetReference(const Observation& now, const ReferencePreview& given) {
  const int N = dims_.horizon;
  bool ref_ok = true;
  const ReferencePreview* detoured = &given;
  if (!detour_spheres_.empty()) {
    detoured_ref_.points = given.points;  // capacity kept after the first step
    DetourAroundSpheres(detour_spheres_, &detoured_ref_);
    detoured = &detoured_ref_;
  }

  const ReferencePreview& ref = *detoured;
  if (tip_term_) {
    if (tip_offset_enabled_) {
      // Task-space output disturbance: the measured tip minus the model's tip at the estimated
      // q (first-order filtered), taken off the whole preview so that the model's tip aims
      // where the real tip must go.
      if (now.tip.allFinite()) {
        // At the q the prediction starts from (the filter's with filtered_q: the raw q's noise
        // would pass into the offset, and from it into the whole preview).
        if (options_.disturbance.filtered_q && disturbance_)
          Kinematics(model_, tip_data_, x_meas_.head(model_.nq()));
        else
          Kinematics(model_, tip_data_, now.q);
        const Eigen::Vector3d raw = now.tip - tip_data_.tip;
        if (raw.allFinite()) {
          if (!have_tip_offset_) {
            tip_offset_ = raw;
            have_tip_offset_ = true;
          } else {
            tip_offset_ += tip_offset_alpha_ * (raw - tip_offset_);
          }
        }
      }
      shifted_ref_.points.resize(ref.points.size());
      for (std::size_t j = 0; j < ref.points.size(); ++j)
        shifted_ref_.points[j] = ref.points[j] - tip_offset_;
      ref_ok = tip_term_->SetReference(shifted_ref_);
    } else {
      ref_ok = tip_term_->SetReference(ref);
    }
  } else if (joint_term_) {
    ref_ok = !ref.points.empty();
    for (int k = 0; ref_ok && k <= N; ++k) {
      const Eigen::Vector3d& r = ref.points[std::min<int>(k, static_cast<int>(ref.points.size()) - 1)];
      if (!r.allFinite()) {
        ref_ok = false;
        break;
      }
      SolveIk(model_, data_, r, options_.ik, q_ik_);
      joint_term_->reference().col(k) = q_ik_;
    }
    if (ref_ok && N >= 1) q_ik_ = joint_term_->reference().col(1);
  }
  return ref_ok;

}

// The tube gain K from the DARE on the prediction model, scaled by the valve-lag check.
void MpcController::UpdateTubeGain() {
  const auto t3 = Clock::now();
  if (options_.tube.enabled) {
    dare_result_ = dare_.Solve(lm_ocp_.Ad, delay_fraction_s_ > 0 ? Bsum_ocp_ : lm_ocp_.Bd, Qk_,
                               Rk_, &P_, &K_);
    if (!dare_result_.ok() || !K_.allFinite()) K_.setZero();
    tube_scale_ = 1.0;
    if (lag_check_) {
      tube_scale_ = lag_check_->Scale(lm_c_.Ac, lm_c_.Bc, K_);
      K_ *= tube_scale_;
    }
  } else {
    K_.setZero();
  }
  stats_.dare_time_s = Seconds(t3, Clock::now());

}

// Constraints at the prediction model, warm start, solve, and the acceptance rules: solved (or
// capped but feasible and moved) and inside its constraints. False: *fallback says why.
bool MpcController::SolvePlan(bool prepared, bool warm_shifted, SolveStatus& status,
                              SolveStatus* fallback) {
  const auto t4 = Clock::now();
  constraints_->Build(lm_ocp_, x_meas_, u_prev_, ocp_.get(), B1_ocp_, delay_steps_, past_,
                      &u_rate_);
  if (warm_shifted) {
    warm_.z.segment(0, dims_.nx) = x_meas_;  // shifted (and refined) by Prepare already
  } else {
    WarmStart();
  }
  solution_ = warm_;
  // Prepared: the feedback phase, one QP (full step) from the prepared point.
  status = prepared ? sqp_->Solve(*ocp_, &solution_, 1) : solver_->Solve(*ocp_, &solution_);
  const auto t5 = Clock::now();
  stats_.solver_time_s = Seconds(t4, t5);
  stats_.iterations = solution_.iterations;

  bool accept = Accepted(status);
  const double violation = ocp_->MaxViolation(solution_.z);  // +inf if not finite / wrong size
  if (!accept && (status == SolveStatus::kIterationLimit || status == SolveStatus::kTimeLimit) &&
      options_.capped_feasibility_tolerance > 0) {
    // A capped iterate is a plan only if the solver moved from the warm start: one that made no
    // iteration (or returned the warm start) would freeze the command while reporting no fallback.
    const bool progressed = solution_.iterations > 0 && solution_.z.size() == warm_.z.size() &&
                            (solution_.z - warm_.z).cwiseAbs().maxCoeff() > 0;
    accept = progressed && violation <= options_.capped_feasibility_tolerance;
  }
  if (accept && !(violation <= options_.feasibility_tolerance)) accept = false;
  if (!accept) {
    if (solution_.z.size() != dims_.num_vars() || !solution_.z.allFinite()) warm_ = OcpSolution();
    // A "solved" answer that breaks its constraints is a numerical failure of the back-end.
    *fallback = Accepted(status) ? SolveStatus::kNumericalFailure : status;
    return false;
  }
  return true;
}

// The accepted plan becomes the command: the tube law u = u_0 + sat(K (x_meas − x_0)), the
// active-constraint count, then the limiter (Finish).
void MpcController::ApplyPlan(SolveStatus status) {
  const int N = dims_.horizon, nu = dims_.nu;
  warm_ = solution_;
  have_plan_ = true;
  can_prepare_ = true;
  steps_since_plan_ = 0;
  for (int k = 0; k < N; ++k) plan_u_.col(k) = solution_.z.segment(dims_.u_offset(k), nu);
  u_nominal_ = plan_u_.col(0);
  // Tube policy u = u_0 + K (x_meas − x_0), the correction limited per entry.
  dx_ = x_meas_ - solution_.z.head(dims_.nx);
  u_cand_.noalias() = K_ * dx_;
  for (int i = 0; i < nu; ++i)
    u_cand_[i] = std::clamp(u_cand_[i], -options_.tube.max_correction_pa, options_.tube.max_correction_pa);
  u_cand_ += u_nominal_;
  stats_.status = status;
  // Active constraints: inequality rows and input bounds within 1e-6 (relative) of a bound.
  {
    const auto& c = ocp_->constraints;
    Eigen::VectorXd& g = constraint_values_;
    if (g.size() != c.num_rows()) g.resize(c.num_rows());  // once: the rows are fixed
    ocp_->ConstraintValues(solution_.z, g);
    int active = 0;
    for (int r = 0; r < c.num_rows(); ++r) {
      if (c.lower[r] == c.upper[r]) continue;
      const double tol = 1e-6 * std::max(1.0, std::max(std::abs(c.lower[r]), std::abs(c.upper[r])));
      if (std::isfinite(c.lower[r]) && g[r] - c.lower[r] <= tol) ++active;
      if (std::isfinite(c.upper[r]) && c.upper[r] - g[r] <= tol) ++active;
    }
    for (int k = 0; k < N; ++k) {
      for (int i = 0; i < nu; ++i) {
        const int j = dims_.u_offset(k) + i;
        const double v = solution_.z[j];
        const double tol = 1e-6 * std::max(1.0, std::abs(v));
        if (std::isfinite(ocp_->z_lower[j]) && v - ocp_->z_lower[j] <= tol) ++active;
        if (std::isfinite(ocp_->z_upper[j]) && ocp_->z_upper[j] - v <= tol) ++active;
      }
    }
    stats_.active_constraints = active;
  }
  Finish(u_cand_);
  if (options_.constraints.rate_from == "nominal") u_rate_ = u_nominal_;
}

const Command& MpcController::Compute(const Observation& now, const ReferencePreview& ref) {
  const auto t0 = Clock::now();
  bool prepared = prepared_;
  const bool warm_shifted = prepared_;  // Prepare shifted (and refined) the warm start
  prepared_ = can_prepare_ = false;     // ApplyPlan allows the next Prepare
  stats_.fallback = false;
  stats_.saturated = false;
  stats_.iterations = 0;
  if (!prepared) {
    stats_.model_time_s = stats_.discretize_time_s = stats_.dare_time_s = 0;
    stats_.prepare_time_s = 0;
  }
  stats_.solver_time_s = 0;
  stats_.active_constraints = 0;
  // Every exit: the estimator's time update with the command sent, then the step's wall time.
  auto finish = [&](bool model_ok) -> const Command& {
    PredictDisturbance(model_ok);
    stats_.solve_time_s = Seconds(t0, Clock::now());
    return command_;
  };
  if (!ObservationValid(now)) {
    Fallback(SolveStatus::kInvalidInput);
    return finish(false);
  }
  have_time_ = true;
  last_time_ = now.time_s;
  // Prepared: the model and the tube gain are those at the plan's prediction of this state
  // (Prepare), unless the measurement is too far from it; then, and unprepared, they are built
  // here, at the measurement.
  if (prepared && !NearPrediction(now)) prepared = false;
  const bool model_ok = prepared || UpdateModelAt(now.q, now.dq);
  Measure(now);
  if (!model_ok) {
    Fallback(SolveStatus::kNumericalFailure);
    return finish(false);
  }
  HoldDisturbance(true);
  if (!SetReference(now, ref)) {
    Fallback(SolveStatus::kInvalidInput);
    return finish(true);
  }
  if (initial_term_) initial_term_->measurement() = x_meas_;
  if (!prepared) UpdateTubeGain();
  SolveStatus status = SolveStatus::kNotRun, fallback = SolveStatus::kNotRun;
  if (!SolvePlan(prepared, warm_shifted, status, &fallback)) {
    Fallback(fallback);
    return finish(true);
  }
  ApplyPlan(status);
  return finish(true);
}

// The prepared linearisation holds for a measurement within split_max_q_rad and
// split_max_dq_radps of the state it was built at (per entry).
bool MpcController::NearPrediction(const Observation& now) const {
  const int nq = model_.nq();
  for (int i = 0; i < nq; ++i) {
    if (!(std::abs(now.q[i] - x_pred_[i]) <= options_.sqp.split_max_q_rad)) return false;
    if (!(std::abs(now.dq[i] - x_pred_[nq + i]) <= options_.sqp.split_max_dq_radps)) return false;
  }
  return true;
}

// Real-time iteration's preparation: the next step's model linearised at the state the plan
// predicts for it (x_1), its tube gain, and rti_iterations − 1 QPs on the problem predicted with
// that state and the next preview, so that the next Compute is one QP from there. Only after a
// step with an accepted plan; otherwise the next Compute does everything.
void MpcController::Prepare(const ReferencePreview& next) {
  prepared_ = false;
  stats_.prepare_time_s = 0;
  const bool fresh_plan = can_prepare_;
  can_prepare_ = false;  // once per step: a second call would predict two steps ahead
  if (!sqp_ || !options_.sqp.split || options_.solver_type != "rti" || !fresh_plan) return;
  const auto t0 = Clock::now();
  const int nq = model_.nq(), nx = dims_.nx;
  x_pred_ = solution_.z.segment(dims_.x_offset(1), nx);
  if (!x_pred_.allFinite() || !UpdateModelAt(x_pred_.head(nq), x_pred_.segment(nq, nq))) {
    stats_.prepare_time_s = Seconds(t0, Clock::now());
    return;  // the next Compute linearises at its measurement (and falls back if that fails)
  }
  // The predicted problem: the measurement taken to be x_1, the estimate held as it stands.
  x_meas_ = x_pred_;
  HoldDisturbance(false);
  if (SetReference(prepare_observation_, next)) {
    if (initial_term_) initial_term_->measurement() = x_meas_;
    UpdateTubeGain();
    const auto t1 = Clock::now();
    constraints_->Build(lm_ocp_, x_meas_, u_prev_, ocp_.get(), B1_ocp_, delay_steps_, past_,
                      &u_rate_);
    WarmStart();
    const int qps = options_.sqp.rti_iterations - 1;
    if (qps > 0) {
      // Refine the warm start on the predicted problem; a failed QP leaves the shifted plan.
      solution_ = warm_;
      const SolveStatus st = sqp_->Solve(*ocp_, &solution_, qps);
      if (Accepted(st) && solution_.z.allFinite()) warm_.z = solution_.z;
      // The warm start of the next Compute is then warm_ as it stands (WarmStart does not shift
      // it again: prepared_).
    }
    // The terms' work at nodes 1..N of that warm start (the tip's kinematics), which Compute
    // changes only at node 0 (x_0 = the measurement): its QP's cost there reuses it.
    if (warm_.z.allFinite()) ocp_->PrepareNodes(warm_.z, 1);
    stats_.solver_time_s = Seconds(t1, Clock::now());
    prepared_ = true;
  }
  stats_.prepare_time_s = Seconds(t0, Clock::now());
}

}  // namespace softmpc
