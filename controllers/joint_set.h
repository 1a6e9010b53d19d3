// Offline joint-set finder for obstacle avoidance (paper Algorithm 1, "Offline computation of
// state constraints"): a convex polytope X = {q | A_I q ≤ b_I} in curvature space whose
// configurations keep the arm outside given obstacles (spheres in the paper; any solid of
// model/obstacle.h here), for the soft-constrained MPC (paper eq.
// soft_MPC: its rows are soft rows of the OCP, MpcConstraintBuilder::SetJointSet).
//
// As in the paper the set is an axis-aligned box q_l ≤ q ≤ q_u, so A_I = [I; −I] (2nq × nq),
// b_I = [q_u; −q_l]. The finder:
//   1. checks the standard limits [−q_limit, q_limit]^nq; if they pass, uses them;
//   2. (Algorithm 1) draws `trials` random boxes q_l^t ~ U(q_l, q_u), q_u^t ~ U(q_l^t, q_u) and
//      keeps the one of largest diagonal ‖q_u^t − q_l^t‖₂ that passes check_inclusion. The
//      paper's listing assigns q_l* ← q_u^t, q_u* ← q_l^t; we read that as a typo (the best
//      box is the candidate box). Its initial best is the zero box; we use the point box at
//      q_start, and require every accepted box to contain q_start (the arm starts in the set);
//   3. (beyond the paper, which says its set is "not fully optimised") grows the best box
//      deterministically: in rounds, each face moves out by q_limit/grow_steps while the new
//      slab passes the collision check, and is refined by bisection when it stops.
// check_inclusion (the paper: "randomly tries different curvature combinations in the interval
// and checks whether obstacles are hit and targets are reached; if most of the targets can be
// reached ... returns True"): (a) no sampled configuration of the box (its corners, its centre
// and box_samples uniform draws; a slab swept by a growing face: samples_per_check) puts a point
// of the arm (model/kinematics.h ArmSamplePoints: every section at quarters of its length and
// every connector end, the tip included; eighths of each section with a non-sphere obstacle,
// so that a thin plate cannot pass between two points) within the arm's radius there +
// clearance_m of an obstacle; (b) at least min_target_fraction of the target configurations that are
// themselves collision-free ("targets away from the obstacle") lie in the box, widened by
// target_tolerance_rad. Sampling cannot prove exclusion; clearance_m is the margin for the
// unsampled configurations and for the arc between frame origins.
//
// Deterministic: a fixed-seed mt19937_64 and our own mapping of its output to [0, 1).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "controllers/ik.h"
#include "model/arm_data.h"
#include "model/arm_model.h"
#include "model/obstacle.h"

namespace softmpc {

struct JointSetOptions {
  double q_limit_rad = 1.5707963267948966;  ///< standard limits ±π/2 per entry (paper)
  int trials = 2000;                        ///< N_trials of Algorithm 1
  int box_samples = 20000;                  ///< random configurations per check_inclusion of a box
  int samples_per_check = 500;              ///< per slab swept by a growing face (thin: denser)
  double clearance_m = 0.01;                ///< margin added to every radius
  double min_target_fraction = 0.6;         ///< "most targets": fraction that must be in the box
  double target_tolerance_rad = 0.0;        ///< a target within this of the box counts as in it
  int grow_steps = 32;                      ///< face step of the growth phase: q_limit/grow_steps
  int bisection_steps = 6;                  ///< refinement of a stopped face
  std::uint64_t seed = 1;
  bool IsValid(std::string* why) const;
};

enum class JointSetStatus {
  kStandardLimits,   ///< [−q_limit, q_limit]^nq is collision-free
  kFound,            ///< a box that passed check_inclusion, target fraction met
  kTooFewTargets,    ///< the best collision-free box misses min_target_fraction of the targets
  kStartInCollision  ///< q_start itself is within an inflated obstacle: no set (A, b empty)
};

struct JointSet {
  Eigen::MatrixXd A;        ///< A_I (2nq × nq) = [I; −I]
  Eigen::VectorXd b;        ///< b_I = [q_upper; −q_lower]
  Eigen::VectorXd q_lower;  ///< rad
  Eigen::VectorXd q_upper;  ///< rad
  JointSetStatus status = JointSetStatus::kStartInCollision;
  int accepted_trials = 0;       ///< random boxes that improved the best (step 2)
  int collision_checks = 0;      ///< configurations checked
  int valid_targets = 0;         ///< collision-free targets
  double target_fraction = 1.0;  ///< of the valid targets, the fraction in the box
  bool usable() const { return status != JointSetStatus::kStartInCollision; }
  /// A q ≤ b + tol for every row.
  bool Contains(const Eigen::Ref<const Eigen::VectorXd>& q, double tol = 0) const;
  std::string Report() const;
};

/// Does any point of the arm at q (ArmSamplePoints: every section at quarters of its length,
/// eighths with a non-sphere obstacle, every connector end, the tip) lie within the arm's
/// radius there + clearance_m of an obstacle (its signed distance, model/obstacle.h)?
bool ConfigurationCollides(const ArmModel& model, ArmData& data,
                           const Eigen::Ref<const Eigen::VectorXd>& q,
                           const std::vector<Obstacle>& obstacles, double clearance_m);

/// Target configurations for the finder: IK of each point (nq × points.size()), each warm-
/// started from the previous solution (the first from q_start). Non-converged points are kept
/// (their q is the damped least-squares best effort).
Eigen::MatrixXd TargetConfigurations(const ArmModel& model,
                                     const std::vector<Eigen::Vector3d>& points,
                                     const Eigen::Ref<const Eigen::VectorXd>& q_start,
                                     const IkOptions& ik);

/// Can the tip reach `target` with q in the set's box? Damped least squares (ik.h) projected
/// onto the box after every step, from *q (warm start; the box centre if its size is wrong),
/// until the tip is within tolerance_m (true) or stops approaching the target (false: *q and
/// data.tip are then the nearest the box allows, locally). Allocation-free once *q is sized.
bool ReachableInSet(const ArmModel& model, ArmData& data, const JointSet& set,
                    const Eigen::Vector3d& target, double tolerance_m, Eigen::VectorXd* q);

/// Algorithm 1 (see the top of this file). targets: nq × M (M may be 0: no target condition).
JointSet FindJointSet(const ArmModel& model, const std::vector<Obstacle>& obstacles,
                      const Eigen::Ref<const Eigen::VectorXd>& q_start,
                      const Eigen::Ref<const Eigen::MatrixXd>& targets,
                      const JointSetOptions& options);

}  // namespace softmpc
