#include "controllers/ik.h"

#include <Eigen/Cholesky>

#include "common/strict_reader.h"
#include "model/kinematics.h"

namespace softmpc {

bool IkOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* s) {
    if (why) *why = s;
    return false;
  };
  if (!(damping >= 0)) return fail("ik.damping must be ≥ 0");
  if (max_iterations < 1) return fail("ik.max_iterations must be ≥ 1");
  if (!(tolerance_m > 0)) return fail("ik.tolerance_m must be > 0");
  if (!(max_step_rad > 0)) return fail("ik.max_step_rad must be > 0");
  return true;
}

IkResult SolveIk(const ArmModel& model, ArmData& data, const Eigen::Vector3d& target,
                 const IkOptions& options, Eigen::Ref<Eigen::VectorXd> q) {
  IkResult result;
  for (int it = 0; it <= options.max_iterations; ++it) {
    Kinematics(model, data, q);
    const Eigen::Vector3d e = target - data.tip;
    result.error_m = e.norm();
    result.iterations = it;
    if (result.error_m <= options.tolerance_m) {
      result.converged = true;
      return result;
    }
    if (it == options.max_iterations) break;
    const auto& J = data.tip_jacobian;
    Eigen::Matrix3d JJt = J * J.transpose();
    JJt.diagonal().array() += options.damping * options.damping;
    const Eigen::Vector3d y = JJt.ldlt().solve(e);
    double step_max = 0;
    for (int i = 0; i < q.size(); ++i) step_max = std::max(step_max, std::abs(J.col(i).dot(y)));
    const double scale = step_max > options.max_step_rad ? options.max_step_rad / step_max : 1.0;
    for (int i = 0; i < q.size(); ++i) q[i] += scale * J.col(i).dot(y);
  }
  return result;
}

void ReadIkOptions(StrictReader& r, IkOptions* o) {
  r.Read("damping", &o->damping, NonNegative(1e6));
  r.Read("max_iterations", &o->max_iterations, 1, 100000);
  r.Read("tolerance_m", &o->tolerance_m, Positive(1.0));
  r.Read("max_step_rad", &o->max_step_rad, Positive(10.0));
  r.Finish();
}

}  // namespace softmpc
