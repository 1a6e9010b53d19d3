// The structured back-end: sequential quadratic programming on the stage-wise form of an Ocp,
// each QP solved by the Riccati interior-point solver (riccati_qp.h) or, condensed, by the dual
// active set (condensed_qp.h), as SqpOptions::qp_backend says (qp_backend.h).
//
// The stage-wise form is read off the Ocp itself, so Ipopt and this back-end solve the same
// problem from the same data. An input dead time of m steps (x_{k+1} depends on u_{k−m} and,
// with a fractional rest, u_{k−m−1}; the inputs with a negative index are already applied and are
// constants of the Ocp) is taken out of the state by a shift: input u_j is placed in stage j + d,
// the stage whose dynamics it first acts on, with d the smallest lag of an input in any row that
// also touches a state (d = m for the MPC's dynamics). Stages 0..d−1 then have no input (their
// states follow from x_0 and the applied commands: the prediction over the dead time), and
// stages N+1..N+d no state. Stage k holds s_k = [x_k (k ≤ N); u_{k−d−1}; …; u_{k−d−L}] (the
// delay line: the inputs of earlier stages a row still needs, those with index ≥ 0) and the
// input u_{k−d} (d ≤ k < N + d); the QP's horizon is N + d:
//   - an equality row with one entry on x_{k+1,i} and every other entry on x_k or on inputs
//     u_j, j ≤ k, is the dynamics of x_{k+1,i}; every x_{k+1} component needs exactly one;
//   - every other row with a state belongs to that state's stage and one without to the stage of
//     its latest input; it may touch only x_k, the input of stage k and the delay line (else the
//     Ocp is not stage-wise and Solve reports kInvalidInput);
//   - node k's cost (ocp.h: w_k = [x_k; u_k; u_{k−1}]): its x_k part is stage k's, its u_k and
//     u_{k−1} part stage k + d's (so d > 0 needs terms whose Hessian does not couple the two,
//     OcpTerm::couples_state_and_input; otherwise d = 0). Terms are asked for a convex Hessian
//     (OcpTerm::RequestConvexHessian: the obstacle penalty's PSD part), and an Ocp with a term
//     that still is not convex() is refused (kInvalidInput);
//   - L, the delay-line length, is the largest lag a row or the node vector needs (≥ 1: the rate
//     rows' u_{k−1}). With the shift L = 1 (2 with a fractional dead time) at any rate; with
//     SqpOptions::dead_time = "delay_line" (d = 0) L grows with m, as nx + L·nu states.
// Variables are scaled by Ocp::variable_scale and general rows by their largest scaled
// coefficient, as Ipopt sees them. Each QP is in the step Δy = y − ȳ from the current iterate ȳ
// (its linear term the cost gradient, its dynamics offset the iterate's defect), so that the QP's
// relative tolerance tightens as the iteration converges.
//
// `rti` (real-time iteration): one QP at the warm start (the previous plan shifted), full step.
// The constraints are linear, so the step is feasible whatever the warm start was; what one
// iteration leaves out is the re-linearisation of the cost (tip kinematics, obstacle penalty).
// With rti_iterations = n > 1, n − 1 more QPs follow from that feasible point with the line
// search of `sqp` (fewer if converged); the fixed count is the method, not a cap: kSolved.
// A second iteration matters where the tip cannot reach the reference: there the Gauss-Newton
// model of the tip cost underestimates its curvature and one full step overshoots, every step
// the other way (a zig-zag along the unreachable square's edges).
// `sqp`: iterated with a backtracking (Armijo) line search on the cost until the step is below
// step_tolerance (or its predicted decrease below cost_tolerance): a fixed point is a KKT point
// of the Ocp.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include "optimal_control/ocp.h"
#include "optimal_control/qp_backend.h"
#include "optimal_control/qp_dump.h"
#include "optimal_control/riccati_qp.h"

namespace softmpc {

struct SqpOptions {
  std::string type = "rti";         ///< "rti" (one QP per call) or "sqp" (to convergence)
  int max_iterations = 30;          ///< sqp: cap on the QPs per call
  int rti_iterations = 1;           ///< rti: QPs per step (the first a full step)
  /// rti: real-time iteration's two phases. The controller prepares the next step between steps
  /// (model, tube gain and rti_iterations − 1 QPs on the problem predicted from the plan); the
  /// step itself, once the measurement arrives, is one QP (mpc_controller.h).
  bool split = true;
  /// rti split: the step re-linearises at its measurement when that is farther than these from
  /// the prediction the preparation used (per entry; rad, rad/s).
  double split_max_q_rad = 0.05;
  double split_max_dq_radps = 1.0;
  /// The tip-tracking term's QP model with the PSD part of its second-order term added to
  /// Gauss-Newton (TipTrackingTerm::set_second_order).
  bool tip_second_order = false;
  double step_tolerance = 1e-9;     ///< sqp: converged when ‖Δy‖∞ ≤ this (scaled variables)
  /// sqp: ... or when the step's first-order cost decrease |∇f·Δz| ≤ this · max(1, |f|)
  double cost_tolerance = 1e-12;
  /// "shift": the dead time taken out of the state (inputs placed at the stage they act on);
  /// "delay_line": every stage carries the inputs still in the dead time in its state (d = 0).
  /// The two give the same QP solution; "shift" keeps the state size independent of the rate.
  std::string dead_time = "shift";
  RiccatiQpOptions qp;
  /// The first QP of a Solve starts its interior point from the previous QP's step of x_0
  /// (clamped into this QP's x_0 bounds) instead of the zero step, the other stages from 0.
  /// The controller sets ȳ_0 to the measurement, and robust_mpc's nominal x_0, free in a box
  /// around it, keeps an offset from it that the zero step loses at every step; the QP and its
  /// solution are the same, only the start is nearer (issue 29's fifth round; on for robust_mpc
  /// by DefaultMpcOptions, where it was measured to pay: pressure_mpc's QPs take more
  /// iterations with it). false: every QP from the zero step.
  bool qp_guess_initial_state = false;
  /// The QP solver (qp_backend.h): "riccati", "condensed" or "auto" (by problem size).
  std::string qp_backend = "auto";
  /// Non-empty: every QP solved is appended to this file with its starting point and result
  /// (optimal_control/qp_dump.h, the format in docs/solver.md), the file opened (truncated) by
  /// the constructor. Empty (the default): no dump, one pointer check per QP.
  std::string dump_qps_file;
  bool IsValid(std::string* why) const;
};

class SqpSolver : public OcpSolver {
 public:
  explicit SqpSolver(const SqpOptions& options = {});
  SolveStatus Solve(Ocp& ocp, OcpSolution* solution) override;
  /// Solve with this many QPs (rti: the first a full step, the rest line-searched; sqp: a cap).
  SolveStatus Solve(Ocp& ocp, OcpSolution* solution, int max_qps);
  std::string name() const override { return options_.type; }
  const SqpOptions& options() const { return options_; }
  /// The QP dump being written (options.dump_qps_file), or null. set_qp_dump replaces it (null:
  /// stop dumping; the previous writer is closed).
  QpDumpWriter* qp_dump() { return dump_.get(); }
  void set_qp_dump(std::unique_ptr<QpDumpWriter> dump) { dump_ = std::move(dump); }

  // Introspection of the last Solve (tests, benchmarks).
  const StageQp& qp() const { return qp_; }
  const RiccatiQpSolution& qp_solution() const { return qp_solution_; }
  /// True when the QPs are solved condensed (qp_backend condensed, or auto's choice).
  bool qp_condensed() const { return qp_solver_.uses_condensed(); }
  int sqp_iterations() const { return sqp_iterations_; }
  /// Wall time of building the QPs (cost and constraints) and of solving them (s).
  double build_time_s() const { return build_time_s_; }
  double qp_time_s() const { return qp_time_s_; }
  /// The delay-line length L of the stage-wise form.
  int delay_line() const { return lag_; }
  /// The dead-time shift d: input u_j is in stage j + d (0 with dead_time = "delay_line").
  int dead_time_shift() const { return shift_; }

 private:
  // Where a constraint entry goes in the stage QP.
  struct Entry {
    int triplet;    ///< index into Ocp::constraints
    int local;      ///< column in [s_k; v_k] (< nx_k: C or A; else D or B at local − nx_k)
    int var;        ///< global variable index
  };
  struct Row {
    int row;                    ///< Ocp row
    int stage = 0;
    int target = 0;             ///< dynamics: component i of x_{k+1}; general: row in stage
    int pivot = -1;             ///< dynamics: triplet of the x_{k+1,i} entry
    std::vector<Entry> entries; ///< all but the pivot
  };

  bool Analyze(const Ocp& ocp);
  bool SameStructure(const Ocp& ocp) const;
  void BuildConstraints(const Ocp& ocp);
  void BuildCost(Ocp& ocp, const Eigen::VectorXd& z);
  /// The step QP at ȳ (ybar_): the absolute constraints shifted by ȳ.
  void ShiftConstraints();
  void ToStages(const Eigen::VectorXd& z, std::vector<Eigen::VectorXd>* x,
                std::vector<Eigen::VectorXd>* u) const;
  void FromStages(const std::vector<Eigen::VectorXd>& x, const std::vector<Eigen::VectorXd>& u,
                  Eigen::VectorXd* z) const;
  /// The stage and its column ([s; v] layout) of node-vector entry i of node k; false when the
  /// entry is a parameter or absent.
  bool NodeSlot(int k, int i, int* stage, int* column) const;
  /// The size of stage k's x part (nx for k ≤ N, else 0) and its number of delay-line slots.
  int StatePart(int k) const { return k <= dims_.horizon ? dims_.nx : 0; }
  int Slots(int k) const { return std::min(std::max(k - shift_, 0), lag_); }
  /// Does stage k have an input (u_{k−d})?
  bool HasInput(int k) const { return k >= shift_ && k - shift_ < dims_.horizon; }

  SqpOptions options_;
  StageQpSolver qp_solver_;
  StageQp qp_;
  RiccatiQpSolution qp_solution_;
  /// The absolute (not step) right-hand sides and bounds, and ȳ in the stage layout.
  std::vector<Eigen::VectorXd> b_abs_, x_lo_abs_, x_hi_abs_, u_lo_abs_, u_hi_abs_, g_lo_abs_,
      g_hi_abs_, ybar_x_, ybar_u_, row_;
  OcpDims dims_;
  int lag_ = 1;
  int shift_ = 0;
  bool analyzed_ = false;
  std::vector<int> structure_row_, structure_col_;  ///< the triplets analysed
  std::vector<bool> structure_soft_;                ///< and which rows were soft
  bool SameSoftRows(const Ocp& ocp) const;
  std::vector<Row> dynamics_, general_;
  Eigen::VectorXd scale_, row_scale_;
  Eigen::VectorXd z_, z_trial_, dz_, grad_, node_grad_;
  Eigen::MatrixXd node_hess_;
  std::unique_ptr<QpDumpWriter> dump_;
  int sqp_iterations_ = 0;
  double build_time_s_ = 0, qp_time_s_ = 0;
};

}  // namespace softmpc
