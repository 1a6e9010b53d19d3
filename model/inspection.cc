#include "model/inspection.h"

#include <fmt/core.h>

#include <cmath>
#include <stdexcept>
#include <string>

#include "model/arm_data.h"
#include "model/dynamics.h"
#include "model/linear_model.h"

namespace softmpc {
namespace {

void CheckState(const char* name, const Eigen::Ref<const Eigen::VectorXd>& v, int n) {
  if (v.size() != n) {
    throw std::invalid_argument(std::string(name) + ": expected " + std::to_string(n) +
                                " values (2 per PCC section), got " + std::to_string(v.size()));
  }
  if (!v.allFinite()) throw std::invalid_argument(std::string(name) + ": not finite");
}

}  // namespace

ModelInspection InspectModel(const ArmModel& model, const Eigen::Ref<const Eigen::VectorXd>& q,
                             const Eigen::Ref<const Eigen::VectorXd>& dq, double ts,
                             bool pressure_states) {
  CheckState("q", q, model.nq());
  CheckState("dq", dq, model.nq());
  // A curvature beyond a full turn per section, or a rate beyond 1e4 rad/s, is a typo, not a
  // state: refused rather than answered with NaN (1e308 overflows the kinematics).
  for (int i = 0; i < q.size(); ++i) {
    if (std::abs(q(i)) > kInspectionMaxQ_rad)
      throw std::invalid_argument(fmt::format(
          "q: entry {} is {:g} rad; a section bends at most a full turn (|θ| ≤ 2π)", i, q(i)));
    if (std::abs(dq(i)) > kInspectionMaxDq_radps)
      throw std::invalid_argument(
          fmt::format("dq: entry {} is {:g} rad/s; expected |θ̇| ≤ 1e4 rad/s", i, dq(i)));
  }
  if (!(ts > 0) || !std::isfinite(ts)) throw std::invalid_argument("ts: must be > 0 (s), got " + std::to_string(ts));
  ArmData data = model.MakeData();
  UpdateModel(model, data, q, dq);
  LinearModelOptions lo;
  lo.pressure_states = pressure_states;
  if (pressure_states) lo.pressure_tau_s = model.params().valves.front().tau_s;
  LinearModelWorkspace ws(model, lo);
  LinearModel lin;
  Discretize(model, data, ts, ws, &lin);

  ModelInspection r;
  r.q = q;
  r.dq = dq;
  r.ts = ts;
  r.pressure_states = pressure_states;
  r.tip = data.tip;
  r.frames = data.frames;
  r.tip_jacobian = data.tip_jacobian;
  r.B = data.B;
  r.c = data.c;
  r.g = data.g;
  r.K = model.K();
  r.D = model.D();
  r.A = model.A();
  r.Ad = lin.Ad;
  r.Bd = lin.Bd;
  r.wd = lin.wd;
  return r;
}

}  // namespace softmpc
