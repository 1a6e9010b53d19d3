// Valve and tube dynamics shared by the plants: per chamber a dead time T_d followed by a
// first-order lag τ,
//
//   ṗ_j(t) = (c_j(t − T_d,j) − p_j(t)) / τ_j,
//
// with c_j the commanded pressure, held piecewise constant between commands and clamped to
// [0, p_max]. The dead time is a delay line of command events (time, value), so it need not be
// a multiple of the step; over an interval where the delayed command is constant, the lag is
// advanced exactly, p ← c + (p − c)·exp(−h/τ).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "model/arm_model.h"
#include "plants/options.h"

namespace softmpc {

struct ActuatorOptions {
  std::vector<double> tau_s;        ///< per chamber, > 0
  std::vector<double> dead_time_s;  ///< per chamber, ≥ 0
  double p_max_pa = 0;              ///< commands are clamped to [0, p_max]
  bool IsValid(std::string* why) const;
  /// From the arm's `valves` and p_max, with the overrides applied to every chamber.
  static ActuatorOptions FromArm(const ArmParams& arm, const ValveOptions& overrides = {});
};

class Actuator {
 public:
  /// Throws std::invalid_argument if !options.IsValid().
  explicit Actuator(const ActuatorOptions& options);

  int num_chambers() const { return static_cast<int>(options_.tau_s.size()); }
  const ActuatorOptions& options() const { return options_; }

  /// Copies `command` clamped to [0, p_max] into `out` and returns true; returns false (out
  /// untouched) if the size is wrong or any entry is NaN or infinite. `clamped` (optional) tells
  /// whether any entry was clamped.
  bool Sanitize(const Eigen::Ref<const Eigen::VectorXd>& command, Eigen::Ref<Eigen::VectorXd> out,
                bool* clamped = nullptr) const;

  /// Pressures p at time t, and the delay line filled with p (commanded p forever before t).
  void Reset(double t, const Eigen::Ref<const Eigen::VectorXd>& pressure);
  /// Commands `command` (already sanitized) from time t on; chamber j feels it from t + T_d,j.
  void Command(double t, const Eigen::Ref<const Eigen::VectorXd>& command);

  /// The earliest time in (after, until) where a delayed command changes, else `until`.
  double NextChange(double after, double until) const;
  /// The delayed commands c(t − T_d) in effect at time t (a change at exactly t counts).
  void DelayedCommand(double t, Eigen::Ref<Eigen::VectorXd> out) const;
  /// Advances the lag exactly from t0 to t1 (t1 ≥ t0) and forgets events before t1.
  void Advance(double t0, double t1);
  /// Forgets events that took effect at or before t (keeps their value as the current input).
  void Forget(double t);

  const Eigen::VectorXd& pressure() const { return pressure_; }
  /// Sets the lag state (CvodePlant integrates it itself).
  void set_pressure(const Eigen::Ref<const Eigen::VectorXd>& p) { pressure_ = p; }
  /// The last command given (sanitized).
  const Eigen::VectorXd& last_command() const { return last_command_; }

  /// Full state (pressures, last command, delay lines) appended to / read from a flat vector.
  void AppendState(std::vector<double>* out) const;
  /// Reads what AppendState wrote starting at *pos; advances *pos. Throws std::invalid_argument
  /// on a malformed state.
  void ReadState(const Eigen::VectorXd& values, int* pos);

 private:
  struct Event {
    double time;
    double value;
  };
  ActuatorOptions options_;
  Eigen::VectorXd pressure_, last_command_, current_;  // current_: delayed command in effect
  std::vector<std::vector<Event>> pending_;            // per chamber, time-ordered
};

}  // namespace softmpc
