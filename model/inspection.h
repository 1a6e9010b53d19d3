// The arm model at one state, everything `softmpc model` prints and the Python module's
// ArmModel.at() returns: kinematics, dynamics and the zero-order-hold linear model.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "model/arm_model.h"

namespace softmpc {

/// Units SI (m, rad, s, Pa, N·m). Index layout of the model (arm_data.h, linear_model.h).
struct ModelInspection {
  Eigen::VectorXd q, dq;  ///< the state (rad, rad/s), 2 per PCC section
  double ts = 0;          ///< sample time of Ad, Bd, wd (s)
  bool pressure_states = false;
  Eigen::Vector3d tip = Eigen::Vector3d::Zero();  ///< E(q), world (m)
  std::vector<Eigen::Isometry3d> frames;          ///< world frames, base first (ArmData::frames)
  Eigen::MatrixXd tip_jacobian;                   ///< dE/dq (3 × nq)
  Eigen::MatrixXd B;                              ///< inertia (nq × nq)
  Eigen::VectorXd c, g;                           ///< Coriolis/centrifugal and gravity torques
  Eigen::MatrixXd K, D, A;                        ///< stiffness, damping, actuation
  Eigen::MatrixXd Ad, Bd;                         ///< x_{k+1} = Ad x_k + Bd u_k + wd
  Eigen::VectorXd wd;
};

/// The sample time `softmpc model` and ArmModel.at() discretise with unless told (15 Hz, the
/// paper's control rate).
constexpr double kInspectionDefaultTs_s = 1.0 / 15.0;
/// The largest |q| (a full turn per section) and |q̇| InspectModel accepts.
constexpr double kInspectionMaxQ_rad = 2 * 3.14159265358979323846;
constexpr double kInspectionMaxDq_radps = 1e4;

/// Evaluates the model at (q, dq) and discretises it with sample time ts (with the valves'
/// pseudo-pressure lag states when pressure_states; τ of the first valve). Throws
/// std::invalid_argument for q or dq of the wrong size, not finite or beyond the bounds above, or
/// ts not > 0.
ModelInspection InspectModel(const ArmModel& model, const Eigen::Ref<const Eigen::VectorXd>& q,
                             const Eigen::Ref<const Eigen::VectorXd>& dq, double ts,
                             bool pressure_states = false);

}  // namespace softmpc
