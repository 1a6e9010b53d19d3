#include "plants/actuator.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace softmpc {
namespace {
// Pending events reserved per chamber, so that commanding allocates nothing in steady use
// (a chamber holds about dead_time / step events; more only grow the buffer).
constexpr std::size_t kReservedEvents = 64;
}  // namespace

bool ActuatorOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& text) {
    if (why) *why = text;
    return false;
  };
  if (tau_s.empty()) return fail("no chambers");
  if (dead_time_s.size() != tau_s.size()) return fail("tau_s and dead_time_s differ in size");
  for (double t : tau_s)
    if (!std::isfinite(t) || t <= 0) return fail("tau_s must be > 0");
  for (double t : dead_time_s)
    if (!std::isfinite(t) || t < 0) return fail("dead_time_s must be ≥ 0");
  if (!std::isfinite(p_max_pa) || p_max_pa <= 0) return fail("p_max must be > 0");
  return true;
}

ActuatorOptions ActuatorOptions::FromArm(const ArmParams& arm, const ValveOptions& overrides) {
  ActuatorOptions o;
  o.p_max_pa = arm.p_max_pa;
  for (const ValveParams& v : arm.valves) {
    o.tau_s.push_back(overrides.scale * overrides.tau_s.value_or(v.tau_s));
    o.dead_time_s.push_back(overrides.scale * overrides.dead_time_s.value_or(v.dead_time_s));
  }
  return o;
}

Actuator::Actuator(const ActuatorOptions& options) : options_(options) {
  std::string why;
  if (!options_.IsValid(&why)) throw std::invalid_argument("ActuatorOptions: " + why);
  const int n = num_chambers();
  pressure_ = Eigen::VectorXd::Zero(n);
  last_command_ = Eigen::VectorXd::Zero(n);
  current_ = Eigen::VectorXd::Zero(n);
  pending_.resize(n);
  for (auto& q : pending_) q.reserve(kReservedEvents);
}

bool Actuator::Sanitize(const Eigen::Ref<const Eigen::VectorXd>& command,
                        Eigen::Ref<Eigen::VectorXd> out, bool* clamped) const {
  if (command.size() != num_chambers() || !command.allFinite()) return false;
  bool any = false;
  for (int j = 0; j < num_chambers(); ++j) {
    const double c = std::clamp(command[j], 0.0, options_.p_max_pa);
    any |= c != command[j];
    out[j] = c;
  }
  if (clamped) *clamped = any;
  return true;
}

void Actuator::Reset(double /*t*/, const Eigen::Ref<const Eigen::VectorXd>& pressure) {
  pressure_ = pressure;
  last_command_ = pressure;
  current_ = pressure;
  for (auto& q : pending_) q.clear();
}

void Actuator::Command(double t, const Eigen::Ref<const Eigen::VectorXd>& command) {
  for (int j = 0; j < num_chambers(); ++j) {
    if (command[j] == last_command_[j]) continue;
    const double te = t + options_.dead_time_s[j];
    auto& q = pending_[j];
    // A command supersedes pending events that would take effect later (only possible if the
    // caller goes back in time; kept for robustness).
    while (!q.empty() && q.back().time >= te) q.pop_back();
    q.push_back({te, command[j]});
  }
  last_command_ = command;
}

double Actuator::NextChange(double after, double until) const {
  double next = until;
  for (const auto& q : pending_) {
    for (const Event& e : q) {
      if (e.time > after) {
        next = std::min(next, e.time);
        break;
      }
    }
  }
  return next;
}

void Actuator::DelayedCommand(double t, Eigen::Ref<Eigen::VectorXd> out) const {
  for (int j = 0; j < num_chambers(); ++j) {
    double v = current_[j];
    for (const Event& e : pending_[j]) {
      if (e.time > t) break;
      v = e.value;
    }
    out[j] = v;
  }
}

void Actuator::Forget(double t) {
  for (int j = 0; j < num_chambers(); ++j) {
    auto& q = pending_[j];
    std::size_t k = 0;
    while (k < q.size() && q[k].time <= t) current_[j] = q[k++].value;
    q.erase(q.begin(), q.begin() + static_cast<std::ptrdiff_t>(k));
  }
}

void Actuator::Advance(double t0, double t1) {
  double a = t0;
  while (a < t1) {
    const double b = NextChange(a, t1);
    for (int j = 0; j < num_chambers(); ++j) {
      // Input over (a, b): the delayed command in effect just after a.
      double c = current_[j];
      for (const Event& e : pending_[j]) {
        if (e.time > a) break;
        c = e.value;
      }
      pressure_[j] = c + (pressure_[j] - c) * std::exp(-(b - a) / options_.tau_s[j]);
    }
    Forget(a);
    a = b;
  }
  Forget(t1);
}

void Actuator::AppendState(std::vector<double>* out) const {
  const int n = num_chambers();
  for (int j = 0; j < n; ++j) out->push_back(pressure_[j]);
  for (int j = 0; j < n; ++j) out->push_back(last_command_[j]);
  for (int j = 0; j < n; ++j) out->push_back(current_[j]);
  for (int j = 0; j < n; ++j) {
    out->push_back(static_cast<double>(pending_[j].size()));
    for (const Event& e : pending_[j]) {
      out->push_back(e.time);
      out->push_back(e.value);
    }
  }
}

void Actuator::ReadState(const Eigen::VectorXd& values, int* pos) {
  const int n = num_chambers();
  auto take = [&]() {
    if (*pos >= values.size()) throw std::invalid_argument("actuator state truncated");
    return values[(*pos)++];
  };
  for (int j = 0; j < n; ++j) pressure_[j] = take();
  for (int j = 0; j < n; ++j) last_command_[j] = take();
  for (int j = 0; j < n; ++j) current_[j] = take();
  for (int j = 0; j < n; ++j) {
    const double count = take();
    if (!(count >= 0) || count != std::floor(count))
      throw std::invalid_argument("bad actuator state");
    pending_[j].clear();
    for (int k = 0; k < static_cast<int>(count); ++k) {
      const double t = take();
      const double v = take();
      pending_[j].push_back({t, v});
    }
  }
}

}  // namespace softmpc
