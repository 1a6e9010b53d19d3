#include "controllers/disturbance_estimator.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace softmpc {

std::string DisturbanceOptions::Invalid(int nq, int nu, std::string* why) const {
  auto fail = [&](const std::string& key, const std::string& s) {
    if (why) *why = s;
    return key;
  };
  if (model != "generalized_force" && model != "input_gain" && model != "force_and_gain")
    return fail("model", "must be generalized_force, input_gain or force_and_gain");
  if (input != "measured" && input != "commanded")
    return fail("input", "must be measured or commanded");
  const struct {
    const char* key;
    double value;
  } positive[] = {{"process_noise.q_rad", process_q_rad},
                  {"process_noise.dq_radps", process_dq_radps},
                  {"process_noise.pressure_pa", process_pressure_pa},
                  {"measurement_noise.q_rad", measurement_q_rad},
                  {"measurement_noise.dq_radps", measurement_dq_radps},
                  {"measurement_noise.pressure_pa", measurement_pressure_pa},
                  {"initial_force_nm", initial_force_nm},
                  {"initial_gain", initial_gain},
                  {"max_force_nm", max_force_nm},
                  {"max_gain", max_gain},
                  {"tip_offset_time_constant_s", tip_offset_time_constant_s}};
  for (const auto& p : positive)
    if (!(p.value > 0 && std::isfinite(p.value)))
      return fail(p.key, "must be a finite standard deviation (or bound) > 0");
  if (!(max_gain < 1)) return fail("max_gain", "must be < 1 (a gain error of −100 % or worse)");
  auto check_vector = [&](const char* key, const Eigen::VectorXd& v, int n, const char* what) {
    if (v.size() != n)
      return fail(key, "must have one entry per " + std::string(what) + " (" +
                           std::to_string(n) + " for this arm), got " + std::to_string(v.size()));
    for (int i = 0; i < v.size(); ++i)
      if (!(v[i] > 0 && std::isfinite(v[i])))
        return fail(key, "must be finite standard deviations > 0");
    return std::string();
  };
  if (has_force()) {
    const std::string k =
        check_vector("process_noise.force_nm", process_force_nm, nq, "curvature coordinate");
    if (!k.empty()) return k;
  }
  if (has_gain()) {
    const std::string k = check_vector("process_noise.gain", process_gain, nu, "pseudo-pressure");
    if (!k.empty()) return k;
  }
  return "";
}

DisturbanceEstimator::DisturbanceEstimator(int nx, int nq, int nu,
                                           const DisturbanceOptions& options)
    : options_(options), nx_(nx), nq_(nq), nu_(nu), ldlt_(nx) {
  if (nq < 1 || nu < 1 || nx < 2 * nq)
    throw std::invalid_argument("DisturbanceEstimator: needs nq, nu ≥ 1 and nx ≥ 2 nq");
  std::string why;
  const std::string key = options.Invalid(nq, nu, &why);
  if (!key.empty()) throw std::invalid_argument("disturbance." + key + " " + why);
  nf_ = options.has_force() ? nq : 0;
  ng_ = options.has_gain() ? nu : 0;
  nt_ = nf_ + ng_;
  nz_ = nx_ + nt_;
  x_.setZero(nx_);
  theta_.setZero(nt_);
  force_.setZero(nq_);
  gain_.setZero(nu_);
  bound_.resize(nt_);
  theta0_var_.resize(nt_);
  w_diag_.resize(nz_);
  if (nf_) {
    bound_.head(nf_).setConstant(options.max_force_nm);
    theta0_var_.head(nf_).setConstant(options.initial_force_nm * options.initial_force_nm);
    w_diag_.segment(nx_, nf_) = options.process_force_nm.array().square().matrix();
  }
  if (ng_) {
    bound_.tail(ng_).setConstant(options.max_gain);
    theta0_var_.tail(ng_).setConstant(options.initial_gain * options.initial_gain);
    w_diag_.tail(ng_) = options.process_gain.array().square().matrix();
  }
  innovation_.setZero(nx_);
  z_tmp_.setZero(nx_);
  v_diag_.resize(nx_);
  for (int i = 0; i < nx_; ++i) {
    const bool q = i < nq_, dq = i >= nq_ && i < 2 * nq_;
    const double w = q ? options.process_q_rad
                       : (dq ? options.process_dq_radps : options.process_pressure_pa);
    const double v = q ? options.measurement_q_rad
                       : (dq ? options.measurement_dq_radps : options.measurement_pressure_pa);
    w_diag_[i] = w * w;
    v_diag_[i] = v * v;
  }
  P_.setZero(nz_, nz_);
  F_.setZero(nz_, nz_);
  FP_.setZero(nz_, nz_);
  S_.setZero(nx_, nx_);
  L_.setZero(nz_, nx_);
  LT_.setZero(nx_, nz_);
  LV_.setZero(nz_, nx_);
  dd_.setZero(nt_);
  ImLH_.setZero(nz_, nz_);
  tmp_.setZero(nz_, nz_);
}

void DisturbanceEstimator::Reset() {
  initialized_ = false;
  have_prediction_ = false;
  theta_.setZero();
  innovation_.setZero();
  Split();
}

void DisturbanceEstimator::Split() {
  if (nf_) force_ = theta_.head(nf_);
  if (ng_) gain_ = theta_.tail(ng_);
}

void DisturbanceEstimator::Update(const Eigen::Ref<const Eigen::VectorXd>& y) {
  if (y.size() != nx_) throw std::invalid_argument("DisturbanceEstimator::Update: wrong size");
  if (!y.allFinite()) {
    have_prediction_ = false;
    return;
  }
  innovation_.setZero();
  if (!initialized_ || !have_prediction_) {
    // (Re)start the state at the measurement; θ̂ and its variance carry over after a gap.
    x_ = y;
    if (initialized_)
      dd_ = P_.diagonal().tail(nt_);
    else
      dd_ = theta0_var_;
    P_.setZero();
    P_.diagonal().head(nx_) = v_diag_;
    P_.diagonal().tail(nt_) = dd_;
    initialized_ = true;
    have_prediction_ = false;
    return;
  }
  innovation_ = y - x_;
  S_ = P_.topLeftCorner(nx_, nx_);
  S_.diagonal() += v_diag_;
  ldlt_.compute(S_);
  // L = P Hᵀ S⁻¹ = (S⁻¹ H P)ᵀ (P and S symmetric).
  LT_ = ldlt_.solve(P_.topRows(nx_));
  L_ = LT_.transpose();
  if (ldlt_.info() != Eigen::Success || !L_.allFinite()) {
    have_prediction_ = false;
    return;
  }
  z_tmp_.noalias() = L_.topRows(nx_) * innovation_;
  x_ += z_tmp_;
  theta_.noalias() += L_.bottomRows(nt_) * innovation_;
  theta_ = theta_.cwiseMax(-bound_).cwiseMin(bound_);
  Split();
  // Joseph form: P = (I − L H) P (I − L H)ᵀ + L V Lᵀ.
  ImLH_.setIdentity();
  ImLH_.leftCols(nx_) -= L_;
  tmp_.noalias() = ImLH_ * P_;
  P_.noalias() = tmp_ * ImLH_.transpose();
  LV_.noalias() = L_ * v_diag_.asDiagonal();
  P_.noalias() += LV_ * L_.transpose();
  have_prediction_ = false;
}

void DisturbanceEstimator::Predict(const Eigen::Ref<const Eigen::MatrixXd>& Ad,
                                   const Eigen::Ref<const Eigen::MatrixXd>& G,
                                   const Eigen::Ref<const Eigen::VectorXd>& input_term) {
  if (!initialized_ || Ad.rows() != nx_ || Ad.cols() != nx_ || G.rows() != nx_ ||
      G.cols() != nt_ || input_term.size() != nx_ || !Ad.allFinite() || !G.allFinite() ||
      !input_term.allFinite()) {
    have_prediction_ = false;
    return;
  }
  z_tmp_.noalias() = Ad * x_;
  z_tmp_.noalias() += G * theta_;
  x_ = z_tmp_ + input_term;
  F_.setIdentity();
  F_.topLeftCorner(nx_, nx_) = Ad;
  F_.topRightCorner(nx_, nt_) = G;
  FP_.noalias() = F_ * P_;
  P_.noalias() = FP_ * F_.transpose();
  P_.diagonal() += w_diag_;
  have_prediction_ = true;
}

}  // namespace softmpc
