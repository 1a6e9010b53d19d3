#include "optimal_control/ipopt_solver.h"

#include <IpIpoptApplication.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>
#include <chrono>
#include <cmath>
#include <stdexcept>

namespace softmpc {

bool IpoptOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* s) {
    if (why) *why = s;
    return false;
  };
  if (!(tol > 0)) return fail("solver.tol must be > 0");
  if (!(acceptable_tol >= tol)) return fail("solver.acceptable_tol must be ≥ tol");
  if (!(constr_viol_tol > 0)) return fail("solver.constr_viol_tol must be > 0");
  if (max_iter < 1) return fail("solver.max_iter must be ≥ 1");
  if (!(max_cpu_time_s > 0)) return fail("solver.max_cpu_time_s must be > 0");
  if (!(max_wall_time_s > 0)) return fail("solver.max_wall_time_s must be > 0");
  if (print_level < 0 || print_level > 12) return fail("solver.print_level must be in [0, 12]");
  if (mu_strategy != "adaptive" && mu_strategy != "monotone")
    return fail("solver.mu_strategy must be 'adaptive' or 'monotone'");
  if (hessian_approximation != "exact" && hessian_approximation != "limited-memory")
    return fail("solver.hessian_approximation must be 'exact' or 'limited-memory'");
  if (!(input_scale_pa > 0)) return fail("solver.input_scale_pa must be > 0");
  return true;
}

namespace {

using Ipopt::Index;
using Ipopt::Number;
using Clock = std::chrono::steady_clock;

// The TNLP sees y = z / s (per variable) and rows g̃ = (G z) / ρ (per row). Soft row r (the j-th)
// gets a slack variable ξ̃_j ≥ 0 after z, in the row's scaled units (ξ = ρ ξ̃), with the cost
// ½ Z ρ² ξ̃² + ζ ρ ξ̃: the row itself becomes g̃ − ξ̃ ≤ upper/ρ (or g̃ + ξ̃ ≥ lower/ρ when it has
// only a lower side); a soft row with both sides gets a second row g̃ + ξ̃ ≥ lower/ρ after the
// Ocp's rows.
class OcpTnlp : public Ipopt::TNLP {
 public:
  void Prepare(Ocp* ocp, OcpSolution* sol, const IpoptOptions& options, Clock::time_point start) {
    ocp_ = ocp;
    sol_ = sol;
    deadline_ = start + std::chrono::duration_cast<Clock::duration>(
                            std::chrono::duration<double>(options.max_wall_time_s));
    wall_stopped_ = false;
    const int nz = ocp->dims().num_vars(), m = ocp->constraints.num_rows();
    scale_ = ocp->variable_scale;
    for (int i = 0; i < nz; ++i)
      if (!(scale_[i] > 0) || !std::isfinite(scale_[i])) scale_[i] = 1.0;
    row_scale_.setZero(m);
    const auto& c = ocp->constraints;
    for (int e = 0; e < c.num_nonzeros(); ++e)
      row_scale_[c.row[e]] = std::max(row_scale_[c.row[e]], std::abs(c.value[e]) * scale_[c.col[e]]);
    for (int r = 0; r < m; ++r)
      if (!(row_scale_[r] > 0)) row_scale_[r] = 1.0;
    soft_rows_.clear();
    second_.clear();
    slack_sign_.clear();
    for (int r = 0; r < m; ++r) {
      if (!c.soft(r)) continue;
      const bool has_hi = std::isfinite(c.upper[r]), has_lo = std::isfinite(c.lower[r]);
      if (!has_hi && !has_lo) continue;  // no side to relax
      slack_sign_.push_back(has_hi ? -1.0 : 1.0);
      if (has_hi && has_lo) second_.push_back(static_cast<int>(soft_rows_.size()));
      soft_rows_.push_back(r);
    }
    // The triplets of each soft row with a second row, for that row's Jacobian.
    row_entries_.assign(soft_rows_.size(), {});
    std::vector<int> slot(m, -1);
    for (int j : second_) slot[soft_rows_[j]] = j;
    for (int e = 0; e < c.num_nonzeros(); ++e)
      if (slot[c.row[e]] >= 0) row_entries_[slot[c.row[e]]].push_back(e);
    z_.resize(nz);
    grad_.resize(nz);
    hess_.resize(ocp->hessian_nonzeros());
    g_.resize(m);
    cached_ = false;
  }
  bool wall_stopped() const { return wall_stopped_; }
  int num_ipopt_vars() const { return ocp_->dims().num_vars() + num_soft(); }
  int num_ipopt_rows() const {
    return ocp_->constraints.num_rows() + static_cast<int>(second_.size());
  }
  Ipopt::SolverReturn status() const { return status_; }

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override {
    n = num_ipopt_vars();
    m = num_ipopt_rows();
    nnz_jac_g = ocp_->constraints.num_nonzeros() + num_soft();
    for (int j : second_) nnz_jac_g += static_cast<Index>(row_entries_[j].size()) + 1;
    nnz_h_lag = ocp_->hessian_nonzeros() + num_soft();
    index_style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Index, Number* x_l, Number* x_u, Index, Number* g_l,
                       Number* g_u) override {
    const int nz = ocp_->dims().num_vars(), m = ocp_->constraints.num_rows();
    for (Index i = 0; i < nz; ++i) {
      x_l[i] = std::isfinite(ocp_->z_lower[i]) ? ocp_->z_lower[i] / scale_[i] : -kBig;
      x_u[i] = std::isfinite(ocp_->z_upper[i]) ? ocp_->z_upper[i] / scale_[i] : kBig;
    }
    for (int j = 0; j < num_soft(); ++j) x_l[nz + j] = 0.0, x_u[nz + j] = kBig;
    const auto& c = ocp_->constraints;
    for (Index r = 0; r < m; ++r) {
      g_l[r] = std::isfinite(c.lower[r]) ? c.lower[r] / row_scale_[r] : -kBig;
      g_u[r] = std::isfinite(c.upper[r]) ? c.upper[r] / row_scale_[r] : kBig;
    }
    for (int j = 0; j < num_soft(); ++j)  // the slack relaxes one side; the other is the second row
      (slack_sign_[j] < 0 ? g_l : g_u)[soft_rows_[j]] = slack_sign_[j] < 0 ? -kBig : kBig;
    for (std::size_t e = 0; e < second_.size(); ++e) {
      const int r = soft_rows_[second_[e]];
      g_l[m + e] = c.lower[r] / row_scale_[r];
      g_u[m + e] = kBig;
    }
    return true;
  }

  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number* z_L, Number* z_U,
                          Index m, bool init_lambda, Number* lambda) override {
    const int nz = ocp_->dims().num_vars();
    const bool have_z = sol_->z.size() == nz && sol_->z.allFinite();
    if (init_x) {
      for (Index i = 0; i < nz; ++i) {
        double v = have_z ? sol_->z[i] : 0.0;
        if (!have_z) {
          const double lo = ocp_->z_lower[i], hi = ocp_->z_upper[i];
          if (std::isfinite(lo) && std::isfinite(hi)) v = 0.5 * (lo + hi);
          else if (std::isfinite(lo)) v = std::max(v, lo);
          else if (std::isfinite(hi)) v = std::min(v, hi);
        }
        x[i] = v / scale_[i];
      }
      // Slacks: the soft rows' violation at the start (Ipopt pushes them inside ξ̃ > 0).
      Unscale(x);
      ocp_->ConstraintValues(z_, g_);
      const auto& c = ocp_->constraints;
      for (int j = 0; j < num_soft(); ++j) {
        const int r = soft_rows_[j];
        const double xi = std::max({0.0, g_[r] - c.upper[r], c.lower[r] - g_[r]});
        x[nz + j] = xi / row_scale_[r];
      }
    }
    const bool have_mult = sol_->has_multipliers && sol_->lambda.size() == m &&
                           sol_->z_lower_mult.size() == n && sol_->z_upper_mult.size() == n;
    if ((init_z || init_lambda) && !have_mult) return false;
    if (init_z) {
      for (Index i = 0; i < n; ++i) {
        const double s = i < nz ? scale_[i] : 1.0;
        z_L[i] = sol_->z_lower_mult[i] * s;
        z_U[i] = sol_->z_upper_mult[i] * s;
      }
    }
    const int mo = ocp_->constraints.num_rows();
    if (init_lambda)
      for (Index r = 0; r < m; ++r) lambda[r] = sol_->lambda[r] * (r < mo ? row_scale_[r] : 1.0);
    return true;
  }

  void Unscale(const Number* x) {
    for (Index i = 0; i < z_.size(); ++i) z_[i] = x[i] * scale_[i];
  }
  // Slack j's cost weights in the scaled slack: ½ a ξ̃² + b ξ̃.
  double SlackQuadratic(int j) const {
    const int r = soft_rows_[j];
    return ocp_->constraints.soft_quadratic[r] * row_scale_[r] * row_scale_[r];
  }
  double SlackLinear(int j) const {
    const int r = soft_rows_[j];
    return ocp_->constraints.soft_linear[r] * row_scale_[r];
  }
  bool Update(const Number* x, bool new_x) {
    if (new_x || !cached_) {
      Unscale(x);
      if (!z_.allFinite()) return false;
      f_ = ocp_->Evaluate(z_, &grad_, hess_.data());
      cached_ = true;
    }
    return std::isfinite(f_) && grad_.allFinite() && hess_.allFinite();
  }

  bool eval_f(Index, const Number* x, bool new_x, Number& obj_value) override {
    if (!Update(x, new_x)) return false;
    obj_value = f_;
    const int nz = ocp_->dims().num_vars();
    for (int j = 0; j < num_soft(); ++j) {
      const double xi = x[nz + j];
      obj_value += (0.5 * SlackQuadratic(j) * xi + SlackLinear(j)) * xi;
    }
    return std::isfinite(obj_value);
  }
  bool eval_grad_f(Index, const Number* x, bool new_x, Number* grad_f) override {
    if (!Update(x, new_x)) return false;
    const int nz = ocp_->dims().num_vars();
    for (Index i = 0; i < nz; ++i) grad_f[i] = grad_[i] * scale_[i];
    for (int j = 0; j < num_soft(); ++j)
      grad_f[nz + j] = SlackQuadratic(j) * x[nz + j] + SlackLinear(j);
    return true;
  }
  bool eval_g(Index, const Number* x, bool new_x, Index, Number* g) override {
    if (new_x || !cached_) Unscale(x);
    if (new_x) cached_ = false;
    ocp_->ConstraintValues(z_, g_);
    const int nz = ocp_->dims().num_vars(), m = ocp_->constraints.num_rows();
    for (Index r = 0; r < m; ++r) g[r] = g_[r] / row_scale_[r];
    for (int j = 0; j < num_soft(); ++j) g[soft_rows_[j]] += slack_sign_[j] * x[nz + j];
    for (std::size_t e = 0; e < second_.size(); ++e) {
      const int j = second_[e];
      g[m + e] = g_[soft_rows_[j]] / row_scale_[soft_rows_[j]] + x[nz + j];
    }
    return true;
  }
  bool eval_jac_g(Index, const Number*, bool, Index, Index, Index* iRow, Index* jCol,
                  Number* values) override {
    const auto& c = ocp_->constraints;
    const int nz = ocp_->dims().num_vars(), m = c.num_rows(), nnz = c.num_nonzeros();
    Index e = 0;
    if (values == nullptr) {
      for (; e < nnz; ++e) iRow[e] = c.row[e], jCol[e] = c.col[e];
      for (int j = 0; j < num_soft(); ++j, ++e) iRow[e] = soft_rows_[j], jCol[e] = nz + j;
      for (std::size_t k = 0; k < second_.size(); ++k) {
        for (int t : row_entries_[second_[k]]) iRow[e] = m + k, jCol[e] = c.col[t], ++e;
        iRow[e] = m + k, jCol[e] = nz + second_[k], ++e;
      }
    } else {
      for (; e < nnz; ++e) values[e] = c.value[e] * scale_[c.col[e]] / row_scale_[c.row[e]];
      for (int j = 0; j < num_soft(); ++j, ++e) values[e] = slack_sign_[j];
      for (std::size_t k = 0; k < second_.size(); ++k) {
        for (int t : row_entries_[second_[k]])
          values[e++] = c.value[t] * scale_[c.col[t]] / row_scale_[c.row[t]];
        values[e++] = 1.0;
      }
    }
    return true;
  }
  bool eval_h(Index, const Number* x, bool new_x, Number obj_factor, Index, const Number*, bool,
              Index nele_hess, Index* iRow, Index* jCol, Number* values) override {
    const auto& rows = ocp_->hessian_rows();
    const auto& cols = ocp_->hessian_cols();
    const int nz = ocp_->dims().num_vars(), nh = ocp_->hessian_nonzeros();
    if (values == nullptr) {
      for (Index e = 0; e < nh; ++e) {
        iRow[e] = rows[e];
        jCol[e] = cols[e];
      }
      for (int j = 0; j < num_soft(); ++j) iRow[nh + j] = jCol[nh + j] = nz + j;
      return true;
    }
    if (!Update(x, new_x)) return false;
    for (Index e = 0; e < nh; ++e)
      values[e] = obj_factor * hess_[e] * scale_[rows[e]] * scale_[cols[e]];
    for (int j = 0; j < num_soft(); ++j) values[nh + j] = obj_factor * SlackQuadratic(j);
    (void)nele_hess;
    return true;
  }

  bool intermediate_callback(Ipopt::AlgorithmMode, Index, Number, Number, Number, Number, Number,
                             Number, Number, Number, Index, const Ipopt::IpoptData*,
                             Ipopt::IpoptCalculatedQuantities*) override {
    if (Clock::now() > deadline_) {
      wall_stopped_ = true;
      return false;
    }
    return true;
  }

  void finalize_solution(Ipopt::SolverReturn status, Index n, const Number* x, const Number* z_L,
                         const Number* z_U, Index m, const Number*, const Number* lambda,
                         Number obj_value, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    status_ = status;
    const int nz = ocp_->dims().num_vars(), mo = ocp_->constraints.num_rows();
    sol_->z.resize(nz);
    sol_->z_lower_mult.resize(n);
    sol_->z_upper_mult.resize(n);
    sol_->lambda.resize(m);
    // Slacks and the second rows are in Ipopt's own scaling (their multipliers are only read
    // back by the next warm start).
    for (Index i = 0; i < n; ++i) {
      const double s = i < nz ? scale_[i] : 1.0;
      if (i < nz) sol_->z[i] = x[i] * s;
      sol_->z_lower_mult[i] = z_L[i] / s;
      sol_->z_upper_mult[i] = z_U[i] / s;
    }
    for (Index r = 0; r < m; ++r) sol_->lambda[r] = lambda[r] / (r < mo ? row_scale_[r] : 1.0);
    sol_->has_multipliers = sol_->z_lower_mult.allFinite() && sol_->z_upper_mult.allFinite() &&
                            sol_->lambda.allFinite();
    sol_->cost = obj_value;
  }

 private:
  Ocp* ocp_ = nullptr;
  OcpSolution* sol_ = nullptr;
  Clock::time_point deadline_;
  bool wall_stopped_ = false;
  Ipopt::SolverReturn status_ = Ipopt::UNASSIGNED;
  int num_soft() const { return static_cast<int>(soft_rows_.size()); }
  static constexpr double kBig = 1e20;
  Eigen::VectorXd scale_, row_scale_, z_, grad_, hess_, g_;
  std::vector<int> soft_rows_;             // the Ocp rows with a slack, in slack order
  std::vector<int> second_;                // slacks (indices) whose row has both sides
  std::vector<double> slack_sign_;         // −1: the slack relaxes the upper side, +1 the lower
  std::vector<std::vector<int>> row_entries_;  // per slack: triplets of its row (second rows)
  double f_ = 0;
  bool cached_ = false;
};

}  // namespace

struct IpoptSolver::Impl {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app;
  Ipopt::SmartPtr<OcpTnlp> tnlp;
};

IpoptSolver::IpoptSolver(const IpoptOptions& options) : options_(options), impl_(new Impl) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("IpoptOptions: " + why);
  impl_->app = IpoptApplicationFactory();
  auto& o = *impl_->app->Options();
  o.SetIntegerValue("print_level", options.print_level);
  o.SetStringValue("sb", "yes");
  o.SetNumericValue("tol", options.tol);
  o.SetNumericValue("acceptable_tol", options.acceptable_tol);
  o.SetNumericValue("constr_viol_tol", options.constr_viol_tol);
  o.SetIntegerValue("max_iter", options.max_iter);
  o.SetNumericValue("max_cpu_time", options.max_cpu_time_s);
  o.SetStringValue("mu_strategy", options.mu_strategy);
  o.SetStringValue("hessian_approximation", options.hessian_approximation);
  o.SetStringValue("jac_c_constant", "yes");
  o.SetStringValue("jac_d_constant", "yes");
  if (options.warm_start_multipliers) {
    o.SetStringValue("warm_start_init_point", "yes");
    o.SetNumericValue("warm_start_bound_push", 1e-6);
    o.SetNumericValue("warm_start_mult_bound_push", 1e-6);
    o.SetNumericValue("mu_init", 1e-4);
  }
  if (impl_->app->Initialize() != Ipopt::Solve_Succeeded)
    throw std::runtime_error("IpoptSolver: Ipopt failed to initialise");
  impl_->tnlp = new OcpTnlp();
}

IpoptSolver::~IpoptSolver() = default;

SolveStatus IpoptSolver::Solve(Ocp& ocp, OcpSolution* solution) {
  const auto start = Clock::now();
  impl_->tnlp->Prepare(&ocp, solution, options_, start);
  // Warm-start multipliers only when we have them; otherwise Ipopt's own initialisation.
  const bool ws = options_.warm_start_multipliers && solution->has_multipliers &&
                  solution->lambda.size() == impl_->tnlp->num_ipopt_rows() &&
                  solution->z_lower_mult.size() == impl_->tnlp->num_ipopt_vars();
  impl_->app->Options()->SetStringValue("warm_start_init_point", ws ? "yes" : "no");
  const Ipopt::ApplicationReturnStatus ret = impl_->app->OptimizeTNLP(impl_->tnlp);
  solution->solve_time_s = std::chrono::duration<double>(Clock::now() - start).count();
  solution->iterations = 0;
  if (auto stats = impl_->app->Statistics(); Ipopt::IsValid(stats))
    solution->iterations = stats->IterationCount();
  SolveStatus status;
  switch (ret) {
    case Ipopt::Solve_Succeeded: status = SolveStatus::kSolved; break;
    case Ipopt::Solved_To_Acceptable_Level: status = SolveStatus::kAcceptable; break;
    case Ipopt::Maximum_Iterations_Exceeded: status = SolveStatus::kIterationLimit; break;
    case Ipopt::Maximum_CpuTime_Exceeded: status = SolveStatus::kTimeLimit; break;
    case Ipopt::User_Requested_Stop:
      status = impl_->tnlp->wall_stopped() ? SolveStatus::kTimeLimit : SolveStatus::kNumericalFailure;
      break;
    case Ipopt::Infeasible_Problem_Detected: status = SolveStatus::kInfeasible; break;
    default: status = SolveStatus::kNumericalFailure; break;
  }
  if (solution->z.size() != ocp.dims().num_vars()) {
    solution->z.setZero(ocp.dims().num_vars());
    solution->has_multipliers = false;
    status = SolveStatus::kNumericalFailure;
  }
  solution->max_violation = ocp.MaxViolation(solution->z);
  if (solution->z.size() == ocp.dims().num_vars() && solution->z.allFinite())
    solution->cost = ocp.Objective(solution->z);
  if (!std::isfinite(solution->max_violation)) status = SolveStatus::kNumericalFailure;
  solution->status = status;
  return status;
}

}  // namespace softmpc
