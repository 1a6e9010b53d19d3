#include "optimal_control/sqp_solver.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

namespace softmpc {
namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

SolveStatus FromQp(QpStatus s) {
  switch (s) {
    case QpStatus::kSolved: return SolveStatus::kSolved;
    case QpStatus::kIterationLimit: return SolveStatus::kIterationLimit;
    case QpStatus::kInfeasible: return SolveStatus::kInfeasible;
    case QpStatus::kNumericalFailure: return SolveStatus::kNumericalFailure;
    case QpStatus::kAcceptable: return SolveStatus::kAcceptable;
  }
  return SolveStatus::kNumericalFailure;
}

}  // namespace

bool SqpOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* s) {
    if (why) *why = s;
    return false;
  };
  if (type != "rti" && type != "sqp") return fail("solver.type must be ipopt, rti or sqp");
  if (max_iterations < 1) return fail("solver.max_sqp_iterations must be ≥ 1");
  if (rti_iterations < 1) return fail("solver.rti_iterations must be ≥ 1");
  if (!(step_tolerance > 0)) return fail("solver.step_tolerance must be > 0");
  if (dead_time != "shift" && dead_time != "delay_line")
    return fail("solver.dead_time must be shift or delay_line");
  if (!IsQpBackend(qp_backend)) return fail("solver.qp must be riccati, condensed or auto");
  return qp.IsValid(why);
}

SqpSolver::SqpSolver(const SqpOptions& options)
    : options_(options), qp_solver_(options.qp_backend, options.qp) {
  if (options.dump_qps_file.empty()) return;
  try {
    dump_ = std::make_unique<QpDumpWriter>(options.dump_qps_file, options.qp,
                                           "SqpSolver (" + options.type + ")");
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(std::string("solver.dump_qps_file: ") + e.what());
  }
}

bool SqpSolver::NodeSlot(int k, int i, int* stage, int* column) const {
  const int nx = dims_.nx, nu = dims_.nu;
  if (i < nx) {
    *stage = k;
    *column = i;
    return true;
  }
  *stage = k + shift_;
  if (i < nx + nu) {  // u_k: the input of stage k + d
    *column = qp_.nx[*stage] + (i - nx);
    return k < dims_.horizon;
  }
  *column = StatePart(*stage) + (i - nx - nu);  // u_{k−1}: slot 1 of s_{k+d}
  return k >= 1;
}

bool SqpSolver::SameSoftRows(const Ocp& ocp) const {
  const int m = ocp.constraints.num_rows();
  if (static_cast<int>(structure_soft_.size()) != m) return false;
  for (int r = 0; r < m; ++r)
    if (ocp.constraints.soft(r) != structure_soft_[r]) return false;
  return true;
}

bool SqpSolver::SameStructure(const Ocp& ocp) const {
  const auto& c = ocp.constraints;
  return ocp.dims().horizon == dims_.horizon && ocp.dims().nx == dims_.nx &&
         ocp.dims().nu == dims_.nu && c.row == structure_row_ && c.col == structure_col_ &&
         SameSoftRows(ocp);
}

bool SqpSolver::Analyze(const Ocp& ocp) {
  analyzed_ = false;
  dims_ = ocp.dims();
  const int N = dims_.horizon, nx = dims_.nx, nu = dims_.nu, nz = dims_.num_vars();
  const int x_end = (N + 1) * nx;
  const auto& c = ocp.constraints;
  const int m = c.num_rows();
  // time(g): k of x_k or j of u_j; is_x; component.
  auto time_of = [&](int g) { return g < x_end ? g / nx : (g - x_end) / nu; };
  auto is_x = [&](int g) { return g < x_end; };
  std::vector<std::vector<int>> by_row(m);
  for (int e = 0; e < c.num_nonzeros(); ++e) {
    if (c.row[e] < 0 || c.row[e] >= m || c.col[e] < 0 || c.col[e] >= nz) return false;
    by_row[c.row[e]].push_back(e);
  }
  dynamics_.assign(N * nx, Row());
  std::vector<bool> found(N * nx, false);
  general_.clear();
  std::vector<int> general_max_x, general_max_u;  // per general row: its latest x and u (−1: none)
  for (int r = 0; r < m; ++r) {
    const auto& es = by_row[r];
    if (es.empty()) continue;  // 0 ∈ [lower, upper] or not: no variable can change it
    int max_x = -1, max_u = -1, n_top = 0, top = -1;
    for (int e : es) {
      const int g = c.col[e];
      if (is_x(g)) max_x = std::max(max_x, time_of(g));
      else max_u = std::max(max_u, time_of(g));
    }
    for (int e : es)
      if (is_x(c.col[e]) && time_of(c.col[e]) == max_x) ++n_top, top = e;
    Row row;
    row.row = r;
    const bool equality = c.lower[r] == c.upper[r] && std::isfinite(c.lower[r]) && !c.soft(r);
    bool dynamics = equality && max_x >= 1 && n_top == 1 && max_u <= max_x - 1;
    if (dynamics) {
      const int t = max_x - 1, i = c.col[top] % nx;
      for (int e : es)
        if (e != top && is_x(c.col[e]) && time_of(c.col[e]) != t) dynamics = false;
      if (dynamics && !found[t * nx + i]) {
        row.stage = t;
        row.target = i;
        row.pivot = top;
        for (int e : es)
          if (e != top) row.entries.push_back({e, -1, c.col[e]});
        found[t * nx + i] = true;
        dynamics_[t * nx + i] = std::move(row);
        continue;
      }
    }
    // A row with a state belongs to that state's stage (every x entry at one time, no later
    // input); one without, to its latest input's (placed below, once the shift is known).
    if (max_x >= 0) {
      if (max_u > max_x) return false;
      for (int e : es)
        if (is_x(c.col[e]) && time_of(c.col[e]) != max_x) return false;  // x of two times
    }
    for (int e : es) row.entries.push_back({e, -1, c.col[e]});
    general_.push_back(std::move(row));
    general_max_x.push_back(max_x);
    general_max_u.push_back(max_u);
  }
  for (bool f : found)
    if (!f) return false;
  // The dead-time shift d: the smallest lag of an input in a row that also has a state (the
  // dynamics' u_{k−m}), when every term keeps x and u apart; at most N − 1 so that every stage
  // keeps a state or an input.
  shift_ = 0;
  bool separable = options_.dead_time == "shift";
  for (const auto& term : ocp.terms()) separable = separable && !term->couples_state_and_input();
  if (separable) {
    int d = N - 1;
    for (const Row& row : dynamics_)
      for (const Entry& en : row.entries)
        if (!is_x(en.var)) d = std::min(d, row.stage - time_of(en.var));
    for (std::size_t n = 0; n < general_.size(); ++n)
      if (general_max_x[n] >= 0)
        for (const Entry& en : general_[n].entries)
          if (!is_x(en.var)) d = std::min(d, general_max_x[n] - time_of(en.var));
    shift_ = std::max(d, 0);
  }
  const int Nq = N + shift_;
  std::vector<int> rows_at(Nq + 1, 0);
  for (std::size_t n = 0; n < general_.size(); ++n) {
    Row& row = general_[n];
    row.stage = general_max_x[n] >= 0 ? general_max_x[n] : general_max_u[n] + shift_;
    row.target = rows_at[row.stage]++;
  }
  // The delay line: the largest lag of an input in any row, counted in stages (≥ 1: the node
  // vector's u_{k−1}).
  auto lag_of = [&](const Row& row, const Entry& en) {
    return is_x(en.var) ? 0 : row.stage - time_of(en.var) - shift_;
  };
  int lag = 1;
  for (const auto* rows : {&dynamics_, &general_})
    for (const Row& row : *rows)
      for (const Entry& en : row.entries) lag = std::max(lag, lag_of(row, en));
  lag_ = lag;
  std::vector<int> nxs(Nq + 1), nus(Nq + 1), ngs(rows_at);
  for (int k = 0; k <= Nq; ++k) {
    nxs[k] = StatePart(k) + nu * Slots(k);
    nus[k] = HasInput(k) ? nu : 0;
  }
  qp_.Resize(nxs, nus, ngs);
  b_abs_ = qp_.b;
  x_lo_abs_ = qp_.x_lo, x_hi_abs_ = qp_.x_hi, u_lo_abs_ = qp_.u_lo, u_hi_abs_ = qp_.u_hi;
  g_lo_abs_ = qp_.g_lo, g_hi_abs_ = qp_.g_hi;
  ybar_x_.resize(Nq + 1);
  ybar_u_.resize(Nq + 1);
  row_.resize(Nq + 1);
  for (int k = 0; k <= Nq; ++k) {
    ybar_x_[k].setZero(nxs[k]);
    ybar_u_[k].setZero(nus[k]);
    row_[k].setZero(ngs[k]);
  }
  // Stage columns: x_t → its component; the input of stage t → the input; the input of stage
  // t − ℓ → slot ℓ of s_t.
  for (auto* rows : {&dynamics_, &general_}) {
    for (Row& row : *rows) {
      for (Entry& en : row.entries) {
        const int l = lag_of(row, en);
        if (l < 0) return false;  // an input after its row's stage
        if (is_x(en.var)) en.local = en.var % nx;
        else if (l == 0) en.local = nxs[row.stage] + (en.var - x_end) % nu;
        else en.local = StatePart(row.stage) + (l - 1) * nu + (en.var - x_end) % nu;
        if (l == 0 && !is_x(en.var) && !HasInput(row.stage)) return false;
      }
    }
  }
  structure_row_ = c.row;
  structure_col_ = c.col;
  structure_soft_.assign(m, false);
  for (int r = 0; r < m; ++r) structure_soft_[r] = c.soft(r);
  const int nw = dims_.node_size();
  scale_.resize(nz);
  row_scale_.resize(static_cast<int>(general_.size()));
  z_.resize(nz);
  z_trial_.resize(nz);
  dz_.resize(nz);
  grad_.resize(nz);
  node_grad_.resize(nw);
  node_hess_.resize(nw, nw);
  qp_solver_.Setup(qp_, &qp_solution_);
  analyzed_ = true;
  return true;
}

void SqpSolver::BuildConstraints(const Ocp& ocp) {
  const int Nq = qp_.horizon, nu = dims_.nu;
  const auto& c = ocp.constraints;
  for (int i = 0; i < scale_.size(); ++i) {
    const double s = ocp.variable_scale[i];
    scale_[i] = s > 0 && std::isfinite(s) ? s : 1.0;
  }
  for (int k = 0; k <= Nq; ++k) {
    if (k < Nq) {
      qp_.A[k].setZero();
      qp_.B[k].setZero();
      b_abs_[k].setZero();
      // The delay line: slot 1 of s_{k+1} is the input of stage k, slot ℓ+1 is slot ℓ of s_k.
      const int o = StatePart(k), on = StatePart(k + 1);
      if (Slots(k + 1) >= 1)
        for (int j = 0; j < nu; ++j) qp_.B[k](on + j, j) = 1.0;
      for (int l = 2; l <= Slots(k + 1); ++l)
        for (int j = 0; j < nu; ++j) qp_.A[k](on + (l - 1) * nu + j, o + (l - 2) * nu + j) = 1.0;
    }
    qp_.C[k].setZero();
    qp_.D[k].setZero();
  }
  // Dynamics: c_p x_{k+1,i} + Σ v_e z_e = rhs  →  y_{k+1,i} = (rhs − Σ v_e s_e y_e) / (c_p s_i).
  for (const Row& row : dynamics_) {
    const int t = row.stage, i = row.target;
    const int gi = dims_.x_offset(t + 1) + i;
    const double d = c.value[row.pivot] * scale_[gi];
    const int nxt = qp_.nx[t];
    for (const Entry& en : row.entries) {
      const double v = -c.value[en.triplet] * scale_[en.var] / d;
      if (en.local < nxt) qp_.A[t](i, en.local) += v;
      else qp_.B[t](i, en.local - nxt) += v;
    }
    b_abs_[t][i] = c.lower[row.row] / d;
  }
  for (std::size_t n = 0; n < general_.size(); ++n) {
    const Row& row = general_[n];
    double rho = 0;
    for (const Entry& en : row.entries)
      rho = std::max(rho, std::abs(c.value[en.triplet]) * scale_[en.var]);
    if (!(rho > 0) || !std::isfinite(rho)) rho = 1.0;
    row_scale_[n] = rho;
    const int t = row.stage, nxt = qp_.nx[t];
    for (const Entry& en : row.entries) {
      const double v = c.value[en.triplet] * scale_[en.var] / rho;
      if (en.local < nxt) qp_.C[t](row.target, en.local) += v;
      else qp_.D[t](row.target, en.local - nxt) += v;
    }
    g_lo_abs_[t][row.target] = c.lower[row.row] / rho;
    g_hi_abs_[t][row.target] = c.upper[row.row] / rho;
    // A soft row's slack in the scaled row: ξ = ρ ξ̃, cost ½ Z ρ² ξ̃² + ζ ρ ξ̃.
    const bool soft = c.soft(row.row);
    qp_.soft_quadratic[t][row.target] = soft ? c.soft_quadratic[row.row] * rho * rho : 0.0;
    qp_.soft_linear[t][row.target] = soft ? c.soft_linear[row.row] * rho : 0.0;
  }
  for (int k = 0; k <= Nq; ++k) {
    x_lo_abs_[k].setConstant(-kInfinity);
    x_hi_abs_[k].setConstant(kInfinity);
    for (int i = 0; i < StatePart(k); ++i) {
      const int g = dims_.x_offset(k) + i;
      x_lo_abs_[k][i] = ocp.z_lower[g] / scale_[g];
      x_hi_abs_[k][i] = ocp.z_upper[g] / scale_[g];
    }
    for (int i = 0; i < qp_.nu[k]; ++i) {
      const int g = dims_.u_offset(k - shift_) + i;
      u_lo_abs_[k][i] = ocp.z_lower[g] / scale_[g];
      u_hi_abs_[k][i] = ocp.z_upper[g] / scale_[g];
    }
  }
}

void SqpSolver::BuildCost(Ocp& ocp, const Eigen::VectorXd& z) {
  const int N = dims_.horizon, nw = dims_.node_size();
  for (int k = 0; k <= qp_.horizon; ++k) {
    qp_.Q[k].setZero();
    qp_.S[k].setZero();
    qp_.R[k].setZero();
    qp_.q[k].setZero();
    qp_.r[k].setZero();
  }
  for (int k = 0; k <= N; ++k) {
    ocp.EvaluateNode(k, z, &node_grad_, &node_hess_);
    // The quadratic model of the step, scaled: ½ ΔyᵀH̃Δy + g̃ᵀΔy with H̃ = S H S, g̃ = S g;
    // entries that are parameters (NodeIndex < 0) or absent (NodeSlot false) dropped, and so are
    // the x–u entries when the shift puts them in two stages (zero: Analyze checked the terms).
    for (int i = 0; i < nw; ++i) {
      int t = 0, a = 0;
      const int gi = ocp.NodeIndex(k, i);
      if (!NodeSlot(k, i, &t, &a) || gi < 0) continue;
      const int nxt = qp_.nx[t];
      const double si = scale_[gi];
      if (a < nxt) qp_.q[t][a] += si * node_grad_[i];
      else qp_.r[t][a - nxt] += si * node_grad_[i];
      for (int j = 0; j < nw; ++j) {
        int tj = 0, b = 0;
        const int gj = ocp.NodeIndex(k, j);
        if (!NodeSlot(k, j, &tj, &b) || gj < 0 || tj != t) continue;
        const double h = si * scale_[gj] * node_hess_(i, j);
        if (a < nxt && b < nxt) qp_.Q[t](a, b) += h;
        else if (a >= nxt && b < nxt) qp_.S[t](a - nxt, b) += h;
        else if (a >= nxt && b >= nxt) qp_.R[t](a - nxt, b - nxt) += h;
      }
    }
  }
}

void SqpSolver::ToStages(const Eigen::VectorXd& z, std::vector<Eigen::VectorXd>* xs,
                         std::vector<Eigen::VectorXd>* us) const {
  const int nu = dims_.nu;
  for (int k = 0; k <= qp_.horizon; ++k) {
    Eigen::VectorXd& x = (*xs)[k];
    const int o = StatePart(k);
    for (int i = 0; i < o; ++i) x[i] = z[dims_.x_offset(k) + i] / scale_[dims_.x_offset(k) + i];
    for (int l = 1; l <= Slots(k); ++l)
      for (int j = 0; j < nu; ++j) {
        const int g = dims_.u_offset(k - l - shift_) + j;
        x[o + (l - 1) * nu + j] = z[g] / scale_[g];
      }
    for (int j = 0; j < qp_.nu[k]; ++j) {
      const int g = dims_.u_offset(k - shift_) + j;
      (*us)[k][j] = z[g] / scale_[g];
    }
  }
}

void SqpSolver::FromStages(const std::vector<Eigen::VectorXd>& xs,
                           const std::vector<Eigen::VectorXd>& us, Eigen::VectorXd* z) const {
  for (int k = 0; k <= qp_.horizon; ++k) {
    for (int i = 0; i < StatePart(k); ++i) {
      const int g = dims_.x_offset(k) + i;
      (*z)[g] = xs[k][i] * scale_[g];
    }
    for (int j = 0; j < qp_.nu[k]; ++j) {
      const int g = dims_.u_offset(k - shift_) + j;
      (*z)[g] = us[k][j] * scale_[g];
    }
  }
}

void SqpSolver::ShiftConstraints() {
  const int N = qp_.horizon;
  for (int k = 0; k <= N; ++k) {
    if (k < N) {
      // Δy_{k+1} = A Δy_k + B Δu_k + (A ȳ_k + B ū_k + b − ȳ_{k+1}): the iterate's defect.
      qp_.b[k] = b_abs_[k] - ybar_x_[k + 1];
      qp_.b[k].noalias() += qp_.A[k] * ybar_x_[k];
      qp_.b[k].noalias() += qp_.B[k] * ybar_u_[k];
    }
    qp_.x_lo[k] = x_lo_abs_[k] - ybar_x_[k];
    qp_.x_hi[k] = x_hi_abs_[k] - ybar_x_[k];
    qp_.u_lo[k] = u_lo_abs_[k] - ybar_u_[k];
    qp_.u_hi[k] = u_hi_abs_[k] - ybar_u_[k];
    row_[k].noalias() = qp_.C[k] * ybar_x_[k];
    row_[k].noalias() += qp_.D[k] * ybar_u_[k];
    qp_.g_lo[k] = g_lo_abs_[k] - row_[k];
    qp_.g_hi[k] = g_hi_abs_[k] - row_[k];
  }
}

SolveStatus SqpSolver::Solve(Ocp& ocp, OcpSolution* solution) {
  return Solve(ocp, solution,
               options_.type == "rti" ? options_.rti_iterations : options_.max_iterations);
}

SolveStatus SqpSolver::Solve(Ocp& ocp, OcpSolution* solution, int max_qps) {
  const auto t0 = Clock::now();
  build_time_s_ = qp_time_s_ = 0;
  sqp_iterations_ = 0;
  solution->has_multipliers = false;
  solution->iterations = 0;
  auto finish = [&](SolveStatus status) {
    solution->status = status;
    solution->solve_time_s = Seconds(t0, Clock::now());
    return status;
  };
  if (!analyzed_ || !SameStructure(ocp)) {
    if (!Analyze(ocp)) return finish(SolveStatus::kInvalidInput);
    // The QP needs a convex model of every term: a term without one is refused, not guessed.
    for (const auto& term : ocp.terms()) {
      term->RequestConvexHessian();
      if (!term->convex()) {
        analyzed_ = false;
        return finish(SolveStatus::kInvalidInput);
      }
    }
  }
  const int nz = dims_.num_vars();
  const auto tb = Clock::now();
  BuildConstraints(ocp);
  build_time_s_ += Seconds(tb, Clock::now());
  if (solution->z.size() == nz && solution->z.allFinite()) z_ = solution->z;
  else z_.setZero();
  const bool rti = options_.type == "rti";
  if (max_qps < 1) return finish(SolveStatus::kInvalidInput);
  SolveStatus status = SolveStatus::kIterationLimit;
  bool qp_ended = false;  // a QP that did not solve ended the iteration
  bool timed_out = false;  // the wall-time budget ended it
  int qp_iterations = 0;
  for (int it = 0; it < max_qps; ++it) {
    const auto t1 = Clock::now();
    BuildCost(ocp, z_);
    ToStages(z_, &ybar_x_, &ybar_u_);
    ShiftConstraints();
    // The step's warm start: stay at ȳ, except x_0 in the first QP (qp_guess_initial_state):
    // the previous QP's step of x_0, in this QP's bounds.
    const bool guess_x0 = options_.qp_guess_initial_state && it == 0 &&
                          qp_solution_.x[0].allFinite();
    if (guess_x0)
      qp_solution_.x[0] = qp_solution_.x[0].cwiseMax(qp_.x_lo[0]).cwiseMin(qp_.x_hi[0]);
    for (std::size_t k = 0; k < qp_solution_.x.size(); ++k)
      if (k > 0 || !guess_x0) qp_solution_.x[k].setZero();
    for (Eigen::VectorXd& e : qp_solution_.u) e.setZero();
    if (dump_) dump_->SetStart(qp_solution_);
    const auto t2 = Clock::now();
    const QpStatus qs = qp_solver_.Solve(qp_, &qp_solution_);
    const auto t3 = Clock::now();
    if (dump_) dump_->Write(qp_, qp_solution_);
    build_time_s_ += Seconds(t1, t2);
    qp_time_s_ += Seconds(t2, t3);
    qp_iterations += qp_solution_.iterations;
    ++sqp_iterations_;
    FromStages(qp_solution_.x, qp_solution_.u, &dz_);
    z_trial_ = z_ + dz_;
    if (qs != QpStatus::kSolved) {
      qp_ended = true;
      status = FromQp(qs);
      // A capped or acceptable QP iterate: the caller checks its feasibility.
      if (qs == QpStatus::kIterationLimit || qs == QpStatus::kAcceptable) z_ = z_trial_;
      break;
    }
    const double step = (dz_.array() / scale_.array()).abs().maxCoeff();
    if (rti && max_qps == 1) {
      z_ = z_trial_;
      status = SolveStatus::kSolved;
      break;
    }
    // z_ is feasible from the second iterate on (the constraints are linear), so the step is a
    // descent direction of the cost on the feasible set: Armijo backtracking on the cost.
    double alpha = 1.0, slope = 0.0, f0 = 0.0;
    if (it > 0) {
      // The objective with the soft rows' exact penalty (its one-sided slope along the step).
      double soft_slope = 0;
      f0 = ocp.Evaluate(z_, &grad_, nullptr) + ocp.SoftPenalty(z_, &dz_, &soft_slope);
      slope = grad_.dot(dz_) + soft_slope;
      while (alpha > 1e-4) {
        z_trial_ = z_ + alpha * dz_;
        if (ocp.Objective(z_trial_) <= f0 + 1e-4 * alpha * std::min(slope, 0.0)) break;
        alpha *= 0.5;
      }
    }
    z_ += alpha * dz_;
    if (Seconds(t0, Clock::now()) > options_.qp.max_wall_time_s) {  // the step's budget spent
      timed_out = true;
      break;
    }
    // Converged: a step below tolerance, or one whose first-order decrease is below the cost's
    // rounding (directions the cost hardly weighs, e.g. u under R = 1e-12/Pa², are then left
    // where the QP's own tolerance put them).
    if (step <= options_.step_tolerance ||
        (it > 0 && std::abs(slope) <= options_.cost_tolerance * std::max(1.0, std::abs(f0)))) {
      status = SolveStatus::kSolved;
      break;
    }
  }
  // rti's fixed count is the method: its last iterate is the answer, not a capped one.
  if (rti && !qp_ended && !timed_out && status == SolveStatus::kIterationLimit)
    status = SolveStatus::kSolved;
  solution->z = z_;
  solution->iterations = qp_iterations;
  solution->cost = ocp.Objective(z_);
  solution->max_violation = ocp.MaxViolation(z_);
  return finish(status);
}

}  // namespace softmpc
