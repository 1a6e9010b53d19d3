#include "controllers/joint_set.h"

#include <Eigen/Cholesky>
#include <cmath>
#include <random>
#include <sstream>
#include <stdexcept>

#include "model/kinematics.h"

namespace softmpc {
namespace {

// Uniform [0, 1) from the top 53 bits (std::uniform_real_distribution is implementation-defined).
class Uniform {
 public:
  explicit Uniform(std::uint64_t seed) : gen_(seed) {}
  double operator()() { return static_cast<double>(gen_() >> 11) * 0x1.0p-53; }
  double operator()(double lo, double hi) { return lo + (hi - lo) * (*this)(); }

 private:
  std::mt19937_64 gen_;
};

class Finder {
 public:
  Finder(const ArmModel& model, const std::vector<Obstacle>& obstacles,
         const Eigen::Ref<const Eigen::MatrixXd>& targets, const JointSetOptions& o)
      : model_(model), data_(model.MakeData()), obstacles_(obstacles), o_(o), rng_(o.seed),
        nq_(model.nq()), q_(model.nq()) {
    for (int j = 0; j < targets.cols(); ++j)
      if (!Collides(targets.col(j))) valid_targets_.push_back(targets.col(j));
  }

  bool Collides(const Eigen::Ref<const Eigen::VectorXd>& q) {
    ++checks_;
    return ConfigurationCollides(model_, data_, q, obstacles_, o_.clearance_m);
  }

  // Collision part of check_inclusion over the box [lo, hi]: corners (up to 2^12), centre,
  // then random samples.
  bool BoxFree(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, int samples) {
    if (nq_ <= kMaxCornerDims) {
      for (long c = 0; c < (1L << nq_); ++c) {
        for (int i = 0; i < nq_; ++i) q_[i] = (c >> i) & 1 ? hi[i] : lo[i];
        if (Collides(q_)) return false;
      }
    }
    q_ = 0.5 * (lo + hi);
    if (Collides(q_)) return false;
    for (int s = 0; s < samples; ++s) {
      for (int i = 0; i < nq_; ++i) q_[i] = rng_(lo[i], hi[i]);
      if (Collides(q_)) return false;
    }
    return true;
  }

  double TargetFraction(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi) const {
    if (valid_targets_.empty()) return 1.0;
    int in = 0;
    for (const auto& t : valid_targets_)
      in += ((t.array() >= lo.array() - o_.target_tolerance_rad) &&
             (t.array() <= hi.array() + o_.target_tolerance_rad))
                .all();
    return static_cast<double>(in) / valid_targets_.size();
  }

  bool CheckInclusion(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi) {
    return TargetFraction(lo, hi) >= o_.min_target_fraction && BoxFree(lo, hi, o_.box_samples);
  }

  // Growth phase: faces move out in rounds of q_limit/grow_steps while the slab they sweep is
  // free; a blocked face is refined by bisection and then stays.
  void Grow(Eigen::VectorXd* lo, Eigen::VectorXd* hi) {
    const double step = o_.q_limit_rad / o_.grow_steps;
    std::vector<bool> frozen(2 * nq_, false);
    bool moved = true;
    while (moved) {
      moved = false;
      for (int f = 0; f < 2 * nq_; ++f) {
        if (frozen[f]) continue;
        const int i = f / 2;
        const bool upper = f % 2 == 0;
        const double from = upper ? (*hi)[i] : (*lo)[i];
        const double limit = upper ? o_.q_limit_rad : -o_.q_limit_rad;
        const double to = upper ? std::min(from + step, limit) : std::max(from - step, limit);
        if (to == from) {
          frozen[f] = true;
          continue;
        }
        if (SlabFree(*lo, *hi, i, from, to)) {
          (upper ? (*hi)[i] : (*lo)[i]) = to;
          moved = true;
          continue;
        }
        double good = from, bad = to;
        for (int b = 0; b < o_.bisection_steps; ++b) {
          const double mid = 0.5 * (good + bad);
          if (SlabFree(*lo, *hi, i, good, mid)) good = mid;
          else bad = mid;
        }
        (upper ? (*hi)[i] : (*lo)[i]) = good;
        frozen[f] = true;
      }
    }
  }

  int checks() const { return checks_; }
  int valid_targets() const { return static_cast<int>(valid_targets_.size()); }
  Uniform& rng() { return rng_; }

 private:
  static constexpr int kMaxCornerDims = 12;

  bool SlabFree(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, int i, double a, double b) {
    Eigen::VectorXd l = lo, h = hi;
    l[i] = std::min(a, b);
    h[i] = std::max(a, b);
    return BoxFree(l, h, o_.samples_per_check);
  }

  ArmModel model_;
  ArmData data_;
  std::vector<Obstacle> obstacles_;
  JointSetOptions o_;
  Uniform rng_;
  int nq_;
  Eigen::VectorXd q_;
  std::vector<Eigen::VectorXd> valid_targets_;
  int checks_ = 0;
};

void SetBox(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, JointSet* s) {
  const int nq = static_cast<int>(lo.size());
  s->q_lower = lo;
  s->q_upper = hi;
  s->A.setZero(2 * nq, nq);
  s->A.topRows(nq).setIdentity();
  s->A.bottomRows(nq) = -Eigen::MatrixXd::Identity(nq, nq);
  s->b.resize(2 * nq);
  s->b << hi, -lo;
}

}  // namespace

bool JointSetOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& s) {
    if (why) *why = s;
    return false;
  };
  if (!(q_limit_rad > 0)) return fail("joint_set.q_limit_rad must be > 0");
  if (trials < 0) return fail("joint_set.trials must be ≥ 0");
  if (samples_per_check < 0 || box_samples < 0)
    return fail("joint_set.samples_per_check and box_samples must be ≥ 0");
  if (!(clearance_m >= 0)) return fail("joint_set.clearance_m must be ≥ 0");
  if (!(min_target_fraction >= 0 && min_target_fraction <= 1))
    return fail("joint_set.min_target_fraction must be in [0, 1]");
  if (!(target_tolerance_rad >= 0)) return fail("joint_set.target_tolerance_rad must be ≥ 0");
  if (grow_steps < 1) return fail("joint_set.grow_steps must be ≥ 1");
  if (bisection_steps < 0) return fail("joint_set.bisection_steps must be ≥ 0");
  return true;
}

bool JointSet::Contains(const Eigen::Ref<const Eigen::VectorXd>& q, double tol) const {
  if (A.rows() == 0 || q.size() != A.cols()) return false;
  return ((A * q - b).array() <= tol).all();
}

std::string JointSet::Report() const {
  std::ostringstream s;
  const char* names[] = {"standard limits", "found", "too few targets", "start in collision"};
  s << "joint set: " << names[static_cast<int>(status)];
  if (q_lower.size() > 0)
    s << ", q_l = [" << q_lower.transpose() << "], q_u = [" << q_upper.transpose() << "]";
  s << ", targets in set " << target_fraction * 100 << " % of " << valid_targets
    << ", improving trials " << accepted_trials << ", configurations checked " << collision_checks;
  return s.str();
}

bool ConfigurationCollides(const ArmModel& model, ArmData& data,
                           const Eigen::Ref<const Eigen::VectorXd>& q,
                           const std::vector<Obstacle>& obstacles, double clearance_m) {
  std::vector<ArmPoint> points;
  ArmSamplePoints(model, data, q, &points, ArmSamplesPerSection(obstacles));
  for (const ArmPoint& x : points)
    if (SignedDistance(obstacles, x.position) < x.radius_m + clearance_m) return true;
  return false;
}

Eigen::MatrixXd TargetConfigurations(const ArmModel& model,
                                     const std::vector<Eigen::Vector3d>& points,
                                     const Eigen::Ref<const Eigen::VectorXd>& q_start,
                                     const IkOptions& ik) {
  ArmData data = model.MakeData();
  Eigen::MatrixXd out(model.nq(), points.size());
  Eigen::VectorXd q = q_start;
  for (std::size_t j = 0; j < points.size(); ++j) {
    SolveIk(model, data, points[j], ik, q);
    out.col(j) = q;
  }
  return out;
}

bool ReachableInSet(const ArmModel& model, ArmData& data, const JointSet& set,
                    const Eigen::Vector3d& target, double tolerance_m, Eigen::VectorXd* q) {
  const int nq = model.nq();
  if (q->size() != nq) *q = 0.5 * (set.q_lower + set.q_upper);
  *q = q->cwiseMax(set.q_lower).cwiseMin(set.q_upper);
  const IkOptions ik;  // the damping and the step cap of the free IK
  constexpr int kSteps = 100;
  constexpr double kStall_m = 1e-9;  // no more progress: the nearest point the box allows
  double last = INFINITY;
  for (int k = 0; k < kSteps; ++k) {
    Kinematics(model, data, *q);
    const Eigen::Vector3d e = target - data.tip;
    const double d = e.norm();
    if (d <= tolerance_m) return true;
    if (last - d < kStall_m) return false;
    last = d;
    // Damped least squares on the coordinates free to move: a coordinate on a face of the box
    // whose descent direction leaves the box is held there (an active-set step, so that one
    // clamped coordinate does not stop the others).
    const auto& J = data.tip_jacobian;
    auto held = [&](int i) {
      const double g = J.col(i).dot(e);  // −∂(½‖e‖²)/∂q_i
      return ((*q)[i] >= set.q_upper[i] && g > 0) || ((*q)[i] <= set.q_lower[i] && g < 0);
    };
    Eigen::Matrix3d JJt = ik.damping * ik.damping * Eigen::Matrix3d::Identity();
    for (int i = 0; i < nq; ++i)
      if (!held(i)) JJt.noalias() += J.col(i) * J.col(i).transpose();
    const Eigen::Vector3d y = JJt.ldlt().solve(e);
    double step = 0;
    for (int i = 0; i < nq; ++i) step = std::max(step, held(i) ? 0.0 : std::abs(J.col(i).dot(y)));
    const double scale = step > ik.max_step_rad ? ik.max_step_rad / step : 1.0;
    for (int i = 0; i < nq; ++i)
      if (!held(i)) (*q)[i] += scale * J.col(i).dot(y);
    *q = q->cwiseMax(set.q_lower).cwiseMin(set.q_upper);
  }
  Kinematics(model, data, *q);
  return (target - data.tip).norm() <= tolerance_m;
}

JointSet FindJointSet(const ArmModel& model, const std::vector<Obstacle>& obstacles,
                      const Eigen::Ref<const Eigen::VectorXd>& q_start,
                      const Eigen::Ref<const Eigen::MatrixXd>& targets,
                      const JointSetOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("JointSetOptions: " + why);
  const int nq = model.nq();
  if (q_start.size() != nq || (targets.cols() > 0 && targets.rows() != nq))
    throw std::invalid_argument("FindJointSet: q_start and targets must have nq rows");
  JointSet set;
  Finder finder(model, obstacles, targets, options);
  set.valid_targets = finder.valid_targets();
  if (finder.Collides(q_start)) {
    set.collision_checks = finder.checks();
    set.status = JointSetStatus::kStartInCollision;
    return set;
  }
  const Eigen::VectorXd ql = Eigen::VectorXd::Constant(nq, -options.q_limit_rad);
  const Eigen::VectorXd qu = Eigen::VectorXd::Constant(nq, options.q_limit_rad);
  if (finder.BoxFree(ql, qu, options.box_samples)) {
    SetBox(ql, qu, &set);
    set.status = JointSetStatus::kStandardLimits;
    set.target_fraction = finder.TargetFraction(ql, qu);
    set.collision_checks = finder.checks();
    return set;
  }
  // Algorithm 1's random search; the best box starts as the point box at q_start.
  Eigen::VectorXd best_l = q_start, best_u = q_start;
  double best_diag = 0;
  Eigen::VectorXd tl(nq), tu(nq);
  Uniform& rng = finder.rng();
  for (int trial = 0; trial < options.trials; ++trial) {
    for (int i = 0; i < nq; ++i) {
      tl[i] = rng(ql[i], qu[i]);
      tu[i] = rng(tl[i], qu[i]);
    }
    const double diag = (tu - tl).norm();
    if (diag <= best_diag) continue;
    if (!((q_start.array() >= tl.array()) && (q_start.array() <= tu.array())).all()) continue;
    if (!finder.CheckInclusion(tl, tu)) continue;
    best_l = tl;
    best_u = tu;
    best_diag = diag;
    ++set.accepted_trials;
  }
  finder.Grow(&best_l, &best_u);
  SetBox(best_l, best_u, &set);
  set.target_fraction = finder.TargetFraction(best_l, best_u);
  set.status = set.target_fraction >= options.min_target_fraction ? JointSetStatus::kFound
                                                                  : JointSetStatus::kTooFewTargets;
  set.collision_checks = finder.checks();
  return set;
}

}  // namespace softmpc
