#include "controllers/curvature_pid_controller.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "common/strict_reader.h"
#include "model/dynamics.h"

namespace softmpc {

bool CurvaturePidOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* s) {
    if (why) *why = s;
    return false;
  };
  if (!command.IsValid(why)) return false;
  auto gains_ok = [](const Eigen::VectorXd& g) {
    return g.size() >= 1 && g.allFinite() && (g.array() >= 0).all();
  };
  if (!gains_ok(kp_pa_per_rad)) return fail("kp_pa_per_rad must be a non-empty list of gains >= 0");
  if (!gains_ok(ki_pa_per_rad_s))
    return fail("ki_pa_per_rad_s must be a non-empty list of gains >= 0");
  if (!gains_ok(kd_pa_s_per_rad))
    return fail("kd_pa_s_per_rad must be a non-empty list of gains >= 0");
  if (!(integral_limit_pa >= 0)) return fail("integral_limit_pa must be >= 0");
  return ik.IsValid(why);
}

CurvaturePidOptions LoadCurvaturePidOptions(const YAML::Node& node, const std::string& source) {
  CurvaturePidOptions o;
  StrictReader r(node, source);
  std::string type = "curvature_pid";
  r.Read("type", &type);
  if (type != "curvature_pid") r.Fail("type", "expected 'curvature_pid', got '" + type + "'");
  ReadTorqueCommandOptions(r, &o.command);
  // A scalar applies to every segment: read as a list of one.
  auto gains = [&](const char* key, Eigen::VectorXd* g) {
    if (!r.Has(key)) return;
    const YAML::Node n = node[key];
    if (n.IsScalar()) {
      double v = 0;
      r.Read(key, &v, NonNegative(1e9));
      *g = Eigen::VectorXd::Constant(1, v);
    } else {
      r.Read(key, g, -1, false, NonNegative(1e9));
    }
  };
  gains("kp_pa_per_rad", &o.kp_pa_per_rad);
  gains("ki_pa_per_rad_s", &o.ki_pa_per_rad_s);
  gains("kd_pa_s_per_rad", &o.kd_pa_s_per_rad);
  r.Read("integral_limit_pa", &o.integral_limit_pa, NonNegative(1e7));
  StrictReader k = r.Child("ik");
  ReadIkOptions(k, &o.ik);
  r.Finish();
  std::string why;
  if (!o.IsValid(&why)) ThrowInvalid(source, why);
  return o;
}

CurvaturePidController::CurvaturePidController(const ArmModel& model,
                                               const CurvaturePidOptions& options)
    : TorqueController(model, options.command), options_(options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("CurvaturePidOptions: " + why);
  const int ns = model.num_segments();
  for (const Eigen::VectorXd* g :
       {&options.kp_pa_per_rad, &options.ki_pa_per_rad_s, &options.kd_pa_s_per_rad}) {
    if (g->size() != 1 && g->size() != ns)
      throw std::invalid_argument("CurvaturePidOptions: a gain list has " +
                                  std::to_string(g->size()) + " entries; the arm has " +
                                  std::to_string(ns) + " segments (give one per segment or one)");
  }
  P_.setZero(model.nu(), model.nq());
  for (int i = 0; i < model.num_sections(); ++i) {
    const int s = model.segment_of_section(i);
    const double w = 1.0 / model.params().segments[s].sections;
    P_(2 * s, 2 * i) = w;
    P_(2 * s + 1, 2 * i + 1) = w;
  }
  q_ref_.setZero(model.nq());
  e_.setZero(model.nu());
  z_.setZero(model.nu());
  z_step_.setZero(model.nu());
  q_error_.setZero(model.nq());
  segment_rate_.setZero(model.nu());
  u_.setZero(model.nu());
}

void CurvaturePidController::ResetLaw(const Observation& first) {
  z_.setZero();
  z_step_.setZero();
  q_ref_.setZero();
  if (first.q.size() == model_.nq() && first.q.allFinite()) q_ref_ = first.q;
}

bool CurvaturePidController::Law(const Observation& now, const ReferencePreview& ref,
                                 Eigen::VectorXd& tau) {
  if (ref.points.empty() || !ref.points.front().allFinite()) return false;
  SolveIk(model_, data_, ref.points.front(), options_.ik, q_ref_);
  if (!q_ref_.allFinite()) {
    q_ref_ = now.q;
    return false;
  }
  UpdateModel(model_, data_, now.q, now.dq);
  q_error_ = q_ref_ - now.q;
  e_.noalias() = P_ * q_error_;
  segment_rate_.noalias() = P_ * now.dq;
  for (int i = 0; i < model_.nu(); ++i) {
    z_step_(i) = Gain(options_.ki_pa_per_rad_s, i) * e_(i) * period();
    u_(i) = Gain(options_.kp_pa_per_rad, i) * e_(i) + z_(i) + z_step_(i) -
            Gain(options_.kd_pa_s_per_rad, i) * segment_rate_(i);
  }
  // τ whose A⁺ is u + A⁺(g + K q): A has full column rank, so A⁺ A u = u.
  tau.noalias() = model_.A() * u_;
  AddGravityElastic(now.q, tau);
  return true;
}

void CurvaturePidController::AfterLimit(const Eigen::VectorXd& u_law,
                                        const Eigen::VectorXd& u_applied) {
  const double lim = options_.integral_limit_pa;
  for (int i = 0; i < model_.nu(); ++i) {
    const double clipped = u_law(i) - u_applied(i);  // > 0: the limiter cut the command down
    const bool winding = std::abs(clipped) > 1e-9 * (1 + std::abs(u_law(i))) &&
                         clipped * z_step_(i) > 0;
    if (!winding) z_(i) = std::clamp(z_(i) + z_step_(i), -lim, lim);
  }
}

}  // namespace softmpc
