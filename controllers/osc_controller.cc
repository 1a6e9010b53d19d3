#include "controllers/osc_controller.h"

#include <stdexcept>

#include "common/strict_reader.h"
#include "model/dynamics.h"

namespace softmpc {

bool OscOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* s) {
    if (why) *why = s;
    return false;
  };
  if (!command.IsValid(why)) return false;
  if (!(kp_per_s2 >= 0)) return fail("kp_per_s2 must be >= 0");
  if (!(kd_per_s >= 0)) return fail("kd_per_s must be >= 0");
  if (!(error_saturation_m >= 0)) return fail("error_saturation_m must be >= 0");
  if (!(k_null_nms >= 0)) return fail("k_null_nms must be >= 0");
  if (null_space != "kinematic" && null_space != "dynamic")
    return fail("null_space must be kinematic or dynamic");
  if (!(pinv_threshold >= 0) || !(pinv_damping >= 0))
    return fail("pinv_threshold must be >= 0 (and pinv_damping >= 0)");
  if (!(inertia_threshold_per_kg >= 0) || !(inertia_damping_per_kg >= 0))
    return fail("inertia_threshold_per_kg must be >= 0 (and inertia_damping_per_kg >= 0)");
  if (!potential_field.IsValid(why)) return false;
  for (const FieldSphere& s : obstacles)
    if (!s.centre.allFinite() || !(s.radius_m >= 0)) return fail("obstacles.centres_m must be finite");
  return true;
}

void ReadPotentialField(StrictReader& r, PotentialFieldOptions* field,
                        std::vector<FieldSphere>* spheres) {
  StrictReader f = r.Child("potential_field");
  f.Read("strength_m2ps2", &field->strength_m2ps2, NonNegative(100.0));
  f.Read("cutoff_m", &field->cutoff_m, Positive(10.0));
  f.Read("radius_m", &field->radius_m, NonNegative(10.0));
  f.Finish();
  StrictReader ob = r.Child("obstacles");
  std::vector<Eigen::Vector3d> centres;
  ob.Read("centres_m", &centres, "[x, y, z] points (m)");
  Eigen::VectorXd radii;
  double radius = field->radius_m;
  ob.Read("radius_m", &radius, NonNegative(10.0));
  if (ob.Has("radii_m")) {
    ob.Read("radii_m", &radii, -1, false, NonNegative(10.0));
    if (radii.size() != static_cast<Eigen::Index>(centres.size()))
      ob.Fail("radii_m", "expected one radius per centre (" + std::to_string(centres.size()) +
                             "), got " + std::to_string(radii.size()));
  }
  ob.Finish();
  spheres->clear();
  for (std::size_t i = 0; i < centres.size(); ++i)
    spheres->push_back({centres[i], radii.size() ? radii(static_cast<Eigen::Index>(i)) : radius});
}

OscOptions LoadOscOptions(const YAML::Node& node, const std::string& source) {
  OscOptions o;
  StrictReader r(node, source);
  std::string type = "osc";
  r.Read("type", &type);
  if (type != "osc") r.Fail("type", "expected 'osc', got '" + type + "'");
  ReadTorqueCommandOptions(r, &o.command);
  r.Read("kp_per_s2", &o.kp_per_s2, NonNegative(1e5));
  r.Read("kd_per_s", &o.kd_per_s, NonNegative(1e4));
  r.Read("error_saturation_m", &o.error_saturation_m, NonNegative(10.0));
  r.Read("k_null_nms", &o.k_null_nms, NonNegative(100.0));
  r.ReadChoice("null_space", {"kinematic", "dynamic"}, &o.null_space);
  r.Read("pinv_threshold", &o.pinv_threshold, NonNegative(10.0));
  r.Read("pinv_damping", &o.pinv_damping, NonNegative(10.0));
  r.Read("inertia_threshold_per_kg", &o.inertia_threshold_per_kg, NonNegative(1e6));
  r.Read("inertia_damping_per_kg", &o.inertia_damping_per_kg, NonNegative(1e6));
  ReadPotentialField(r, &o.potential_field, &o.obstacles);
  r.Finish();
  std::string why;
  if (!o.IsValid(&why)) ThrowInvalid(source, why);
  return o;
}

OscController::OscController(const ArmModel& model, const OscOptions& options)
    : TorqueController(model, options.command), options_(options), llt_(model.nq()),
      pinv_(3, model.nq()) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("OscOptions: " + why);
  const int nq = model.nq();
  J_.setZero(3, nq);
  binv_jt_.setZero(nq, 3);
  jbar_.setZero(nq, 3);
  null_.setZero(nq, nq);
  lambda_.setZero();
}

bool OscController::Law(const Observation& now, const ReferencePreview& ref,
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
  ddx_d_ = ddr + options_.kp_per_s2 * e + options_.kd_per_s * (dr - tip_velocity_) +
           PotentialFieldAcceleration(options_.obstacles, options_.potential_field, x);
  llt_.compute(data_.B);
  if (llt_.info() != Eigen::Success) return false;
  binv_jt_ = J_.transpose();
  llt_.solveInPlace(binv_jt_);
  m_.noalias() = J_ * binv_jt_;
  lambda_ = DampedInverse(m_, options_.inertia_threshold_per_kg, options_.inertia_damping_per_kg);
  if (options_.null_space == "dynamic")
    jbar_.noalias() = binv_jt_ * lambda_;
  else
    pinv_.Compute(J_, options_.pinv_threshold, options_.pinv_damping, jbar_);
  null_.noalias() = -J_.transpose() * jbar_.transpose();
  null_.diagonal().array() += 1.0;
  tau.noalias() = J_.transpose() * (lambda_ * ddx_d_);
  tau.noalias() -= options_.k_null_nms * null_ * now.dq;
  AddGravityElastic(now.q, tau);
  return true;
}

}  // namespace softmpc
