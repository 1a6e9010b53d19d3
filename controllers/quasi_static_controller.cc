#include "controllers/quasi_static_controller.h"

#include <chrono>
#include <cmath>
#include <stdexcept>

#include "controllers/option_reader.h"
#include "model/actuation.h"
#include "model/statics.h"

namespace softmpc {

bool QuasiStaticOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* s) {
    if (why) *why = s;
    return false;
  };
  if (!(period_s > 0)) return fail("period_s must be > 0");
  if (!(du_max_pa > 0)) return fail("du_max_pa must be > 0");
  if (!(gain > 0 && gain <= 1)) return fail("gain must be in (0, 1]");
  return ik.IsValid(why);
}

QuasiStaticOptions LoadQuasiStaticOptions(const YAML::Node& node, const std::string& source) {
  QuasiStaticOptions o;
  OptionReader r(node, source);
  std::string type = "quasi_static";
  r.Read("type", &type);
  if (type != "quasi_static") r.Fail("type", "expected 'quasi_static', got '" + type + "'");
  r.Read("period_s", &o.period_s);
  r.Read("du_max_pa", &o.du_max_pa);
  r.Read("gain", &o.gain);
  OptionReader k = r.Child("ik");
  k.Read("damping", &o.ik.damping);
  k.Read("max_iterations", &o.ik.max_iterations);
  k.Read("tolerance_m", &o.ik.tolerance_m);
  k.Read("max_step_rad", &o.ik.max_step_rad);
  k.Finish();
  r.Finish();
  std::string why;
  if (!o.IsValid(&why)) throw ConfigError(source, "<options>", why);
  return o;
}

QuasiStaticController::QuasiStaticController(const ArmModel& model,
                                             const QuasiStaticOptions& options)
    : model_(model), options_(options), data_(model.MakeData()),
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
  u_prev_.setZero();
  if (first.chamber_pressures.size() == model_.num_chambers() &&
      first.chamber_pressures.allFinite()) {
    Eigen::VectorXd p = first.chamber_pressures.cwiseMax(0.0).cwiseMin(model_.p_max());
    ChamberToPseudo(model_, p, u_prev_);
  }
  limiter_.ProjectAdmissible(u_prev_);
  q_ik_.setZero();
  if (first.q.size() == model_.nq() && first.q.allFinite()) q_ik_ = first.q;
  command_.pseudo_pressures = u_prev_;
  limiter_.ToChambers(u_prev_, command_.chamber_pressures);
}

const Command& QuasiStaticController::Compute(const Observation&, const ReferencePreview& ref) {
  const auto t0 = std::chrono::steady_clock::now();
  stats_.fallback = false;
  stats_.iterations = 0;
  bool ok = !ref.points.empty() && ref.points.front().allFinite();
  if (ok) {
    const IkResult ik = SolveIk(model_, data_, ref.points.front(), options_.ik, q_ik_);
    stats_.iterations = ik.iterations;
    ok = q_ik_.allFinite();
    if (!ok) q_ik_.setZero();
  }
  if (ok) {
    StaticPseudoPressure(model_, data_, q_ik_, u_star_);
    ok = u_star_.allFinite();
  }
  if (ok) {
    limiter_.ProjectAdmissible(u_star_);
    u_cand_ = u_prev_ + options_.gain * (u_star_ - u_prev_);
    stats_.status = SolveStatus::kSolved;
  } else {
    u_cand_ = u_prev_;
    stats_.status = SolveStatus::kInvalidInput;
    stats_.fallback = true;
    ++stats_.fallback_count;
  }
  stats_.saturated = limiter_.Apply(u_prev_, u_cand_);
  u_prev_ = u_cand_;
  command_.pseudo_pressures = u_cand_;
  limiter_.ToChambers(u_cand_, command_.chamber_pressures);
  const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  stats_.solve_time_s = dt;
  stats_.solver_time_s = dt;
  return command_;
}

}  // namespace softmpc
