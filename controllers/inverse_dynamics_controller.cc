#include "controllers/inverse_dynamics_controller.h"

#include <stdexcept>

#include "common/strict_reader.h"
#include "model/dynamics.h"

namespace softmpc {

bool InverseDynamicsOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* s) {
    if (why) *why = s;
    return false;
  };
  if (!command.IsValid(why)) return false;
  if (!(kp_per_s2 >= 0)) return fail("kp_per_s2 must be >= 0");
  if (!(kd_per_s >= 0)) return fail("kd_per_s must be >= 0");
  if (!(k_null_per_s >= 0)) return fail("k_null_per_s must be >= 0");
  if (!(error_saturation_m >= 0)) return fail("error_saturation_m must be >= 0");
  if (!(pinv_threshold >= 0) || !(pinv_damping >= 0))
    return fail("pinv_threshold must be >= 0 (and pinv_damping >= 0)");
  return true;
}

InverseDynamicsOptions LoadInverseDynamicsOptions(const YAML::Node& node,
                                                  const std::string& source) {
  InverseDynamicsOptions o;
  StrictReader r(node, source);
  std::string type = "inverse_dynamics";
  r.Read("type", &type);
  if (type != "inverse_dynamics") r.Fail("type", "expected 'inverse_dynamics', got '" + type + "'");
  ReadTorqueCommandOptions(r, &o.command);
  r.Read("kp_per_s2", &o.kp_per_s2, NonNegative(1e5));
  r.Read("kd_per_s", &o.kd_per_s, NonNegative(1e4));
  r.Read("k_null_per_s", &o.k_null_per_s, NonNegative(1e4));
  r.Read("error_saturation_m", &o.error_saturation_m, NonNegative(10.0));
  r.Read("pinv_threshold", &o.pinv_threshold, NonNegative(10.0));
  r.Read("pinv_damping", &o.pinv_damping, NonNegative(10.0));
  r.Finish();
  std::string why;
  if (!o.IsValid(&why)) ThrowInvalid(source, why);
  return o;
}

InverseDynamicsController::InverseDynamicsController(const ArmModel& model,
                                                     const InverseDynamicsOptions& options)
    : TorqueController(model, options.command), options_(options), pinv_(3, model.nq()) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("InverseDynamicsOptions: " + why);
  const int nq = model.nq();
  J_.setZero(3, nq);
  jbar_.setZero(nq, 3);
  null_.setZero(nq, nq);
  ddq_ref_.setZero(nq);
  scratch_q_.setZero(nq);
}

bool InverseDynamicsController::Law(const Observation& now, const ReferencePreview& ref,
                                    Eigen::VectorXd& tau) {
  Eigen::Vector3d r, dr, ddr;
  if (!ReferenceDerivatives(ref, period(), &r, &dr, &ddr)) return false;
  UpdateModel(model_, data_, now.q, now.dq);
  J_ = data_.tip_jacobian;
  const Eigen::Vector3d x = TipOf(now);
  Eigen::Vector3d e = r - x;
  const double en = e.norm();
  if (options_.error_saturation_m > 0 && en > options_.error_saturation_m)
    e *= options_.error_saturation_m / en;
  tip_velocity_.noalias() = J_ * now.dq;
  ddx_d_ = ddr + options_.kp_per_s2 * e + options_.kd_per_s * (dr - tip_velocity_);
  // Overwrites data_'s kinematics (not its dynamics): J_ and x are taken above.
  const Eigen::Vector3d jdot_dq =
      TipVelocityProductAcceleration(model_, data_, now.q, now.dq, scratch_q_);
  pinv_.Compute(J_, options_.pinv_threshold, options_.pinv_damping, jbar_);
  null_.noalias() = -jbar_ * J_;
  null_.diagonal().array() += 1.0;
  ddq_ref_.noalias() = jbar_ * (ddx_d_ - jdot_dq);
  ddq_ref_.noalias() -= options_.k_null_per_s * null_ * now.dq;
  tau.noalias() = data_.B * ddq_ref_;
  tau += data_.c;
  tau.noalias() += model_.D() * now.dq;
  AddGravityElastic(now.q, tau);
  return true;
}

}  // namespace softmpc
