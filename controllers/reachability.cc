#include "controllers/reachability.h"

#include <algorithm>
#include <Eigen/LU>

#include "controllers/ik.h"
#include "model/actuation.h"
#include "model/arm_data.h"
#include "model/kinematics.h"
#include "model/statics.h"

namespace softmpc {

Reachability StaticReachability(const ArmModel& arm,
                                const std::function<Eigen::Vector3d(double)>& path, double t0,
                                double t1, int samples) {
  Reachability r;
  ArmData data = arm.MakeData();
  Eigen::VectorXd q = Eigen::VectorXd::Zero(arm.nq()), u(arm.nu());
  IkOptions ik;
  ik.max_iterations = 200;
  Eigen::VectorXd q_try(arm.nq()), q_best(arm.nq());
  for (int i = 0; i < samples; ++i) {
    const double t = samples > 1 ? t0 + (t1 - t0) * i / (samples - 1) : t0;
    const Eigen::Vector3d target = path(t);
    const IkResult res = SolveIk(arm, data, target, ik, q);
    r.worst_ik_error_m = std::max(r.worst_ik_error_m, res.error_m);
    StaticPseudoPressure(arm, data, q, u);
    double best = HexagonLoad(arm, u);
    q_best = q;
    // A redundant arm reaches the point along a family of configurations: scan it along the
    // Jacobian's null space (re-solving the IK from each shifted start) for the least load.
    if (arm.nq() > 3 && res.error_m <= 1e-3) {
      Kinematics(arm, data, q);
      const Eigen::MatrixXd kernel = Eigen::FullPivLU<Eigen::MatrixXd>(data.tip_jacobian).kernel();
      for (int c = 0; c < kernel.cols(); ++c) {
        const Eigen::VectorXd n = kernel.col(c).normalized();
        for (double step = -0.8; step <= 0.8 + 1e-9; step += 0.1) {
          q_try = q + step * n;
          if (SolveIk(arm, data, target, ik, q_try).error_m > 1e-6) continue;
          StaticPseudoPressure(arm, data, q_try, u);
          const double load = HexagonLoad(arm, u);
          if (load < best) best = load, q_best = q_try;
        }
      }
    }
    q = q_best;
    r.peak_load = std::max(r.peak_load, best);
    ++r.samples;
  }
  return r;
}

}  // namespace softmpc
