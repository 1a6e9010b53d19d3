#include "controllers/quasi_static_controller.h"

#include <chrono>
#include <cmath>
#include <Eigen/Cholesky>
#include <stdexcept>

#include "common/strict_reader.h"
#include "model/actuation.h"
#include "model/kinematics.h"
#include "model/statics.h"

namespace softmpc {

bool QuasiStaticOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* s) {
    if (why) *why = s;
    return false;
  };
  if (mode != "closed_loop" && mode != "feedforward")
    return fail("mode must be closed_loop or feedforward");
  if (!(period_s > 0)) return fail("period_s must be > 0");
  if (!(feedback_gain > 0 && feedback_gain <= 1)) return fail("feedback_gain must be in (0, 1]");
  if (!(max_offset_m >= 0 && max_offset_m < 1)) return fail("max_offset_m must be in [0, 1)");
  if (!(du_max_pa > 0)) return fail("du_max_pa must be > 0");
  if (!(gain > 0 && gain <= 1)) return fail("gain must be in (0, 1]");
  return ik.IsValid(why);
}

QuasiStaticOptions LoadQuasiStaticOptions(const YAML::Node& node, const std::string& source) {
  QuasiStaticOptions o;
  StrictReader r(node, source);
  std::string type = "quasi_static";
  r.Read("type", &type);
  if (type != "quasi_static") r.Fail("type", "expected 'quasi_static', got '" + type + "'");
  r.ReadChoice("mode", {"closed_loop", "feedforward"}, &o.mode);
  r.Read("period_s", &o.period_s, Positive(10.0));
  r.Read("du_max_pa", &o.du_max_pa, Positive(1e6));
  r.Read("gain", &o.gain, Positive(1.0));
  r.Read("feedback_gain", &o.feedback_gain, Positive(1.0));
  r.Read("max_offset_m", &o.max_offset_m, {0.0, 1.0, false, true});
  StrictReader k = r.Child("ik");
  ReadIkOptions(k, &o.ik);
  r.Finish();
  std::string why;
  if (!o.IsValid(&why)) ThrowInvalid(source, why);
  return o;
}

QuasiStaticController::QuasiStaticController(const ArmModel& model,
                                             const QuasiStaticOptions& options)
    : model_(model), options_(options), data_(model.MakeData()), statics_(model_),
      limiter_(model, options.du_max_pa, 0.0) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("QuasiStaticOptions: " + why);
  q_ik_.setZero(model.nq());
  u_star_.setZero(model.nu());
  u_prev_.setZero(model.nu());
  u_cand_.setZero(model.nu());
  command_.pseudo_pressures.setZero(model.nu());
  command_.chamber_pressures.setZero(model.num_chambers());
}

void QuasiStaticController::Reset(const Observation& first) {
  stats_ = ControllerStats();
  limiter_.FromMeasured(first.chamber_pressures, u_prev_);
  offset_.setZero();
  q_ik_.setZero();
  if (first.q.size() == model_.nq() && first.q.allFinite()) q_ik_ = first.q;
  command_.pseudo_pressures = u_prev_;
  limiter_.ToChambers(u_prev_, command_.chamber_pressures);
}

bool QuasiStaticController::StaticStep(const Eigen::Vector3d& target) {
  const IkResult ik = SolveIk(model_, data_, target, options_.ik, q_ik_);
  stats_.iterations = ik.iterations;
  if (!q_ik_.allFinite()) {
    q_ik_.setZero();
    return false;
  }
  StaticPseudoPressure(model_, data_, q_ik_, u_star_, statics_);
  if (!u_star_.allFinite()) return false;
  limiter_.ProjectAdmissible(u_star_);
  u_cand_ = u_prev_ + options_.gain * (u_star_ - u_prev_);
  return true;
}

bool QuasiStaticController::ClosedLoopStep(const Observation& now, const ReferencePreview& ref) {
  if (now.q.size() != model_.nq() || !now.q.allFinite()) return false;
  Eigen::Vector3d tip = now.tip;
  if (!tip.allFinite()) {
    Kinematics(model_, data_, now.q);
    tip = data_.tip;
  }
  const Eigen::Vector3d e = ref.points.front() - tip;
  if (!e.allFinite()) return false;
  // Integrate the measured error into the task-space offset (bounded: anti-windup).
  offset_ += options_.feedback_gain * e;
  const double n = offset_.norm();
  if (n > options_.max_offset_m) offset_ *= options_.max_offset_m / n;
  return StaticStep(ref.points.front() + offset_);
}

const Command& QuasiStaticController::Compute(const Observation& now,
                                              const ReferencePreview& ref) {
  const auto t0 = std::chrono::steady_clock::now();
  stats_.fallback = false;
  stats_.iterations = 0;
  bool ok = !ref.points.empty() && ref.points.front().allFinite();
  if (ok)
    ok = options_.mode == "feedforward" ? StaticStep(ref.points.front()) : ClosedLoopStep(now, ref);
  if (ok) {
    stats_.status = SolveStatus::kSolved;
  } else {
    u_cand_ = u_prev_;
    stats_.status = SolveStatus::kInvalidInput;
    stats_.fallback = true;
    ++stats_.fallback_count;
  }
  stats_.saturated = limiter_.Apply(u_prev_, u_cand_);
  FinishStep(limiter_, u_cand_, u_prev_, command_, stats_, t0);
  return command_;
}

}  // namespace softmpc
