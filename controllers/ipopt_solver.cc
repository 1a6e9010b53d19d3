#include "controllers/ipopt_solver.h"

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

// The TNLP sees y = z / s (per variable) and rows g̃ = (G z) / ρ (per row).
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
    z_.resize(nz);
    grad_.resize(nz);
    hess_.resize(ocp->hessian_nonzeros());
    g_.resize(m);
    cached_ = false;
  }
  bool wall_stopped() const { return wall_stopped_; }
  Ipopt::SolverReturn status() const { return status_; }

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override {
    n = ocp_->dims().num_vars();
    m = ocp_->constraints.num_rows();
    nnz_jac_g = ocp_->constraints.num_nonzeros();
    nnz_h_lag = ocp_->hessian_nonzeros();
    index_style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Index n, Number* x_l, Number* x_u, Index m, Number* g_l,
                       Number* g_u) override {
    constexpr double kBig = 1e20;
    for (Index i = 0; i < n; ++i) {
      x_l[i] = std::isfinite(ocp_->z_lower[i]) ? ocp_->z_lower[i] / scale_[i] : -kBig;
      x_u[i] = std::isfinite(ocp_->z_upper[i]) ? ocp_->z_upper[i] / scale_[i] : kBig;
    }
    const auto& c = ocp_->constraints;
    for (Index r = 0; r < m; ++r) {
      g_l[r] = std::isfinite(c.lower[r]) ? c.lower[r] / row_scale_[r] : -kBig;
      g_u[r] = std::isfinite(c.upper[r]) ? c.upper[r] / row_scale_[r] : kBig;
    }
    return true;
  }

  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number* z_L, Number* z_U,
                          Index m, bool init_lambda, Number* lambda) override {
    const bool have_z = sol_->z.size() == n && sol_->z.allFinite();
    if (init_x) {
      for (Index i = 0; i < n; ++i) {
        double v = have_z ? sol_->z[i] : 0.0;
        if (!have_z) {
          const double lo = ocp_->z_lower[i], hi = ocp_->z_upper[i];
          if (std::isfinite(lo) && std::isfinite(hi)) v = 0.5 * (lo + hi);
          else if (std::isfinite(lo)) v = std::max(v, lo);
          else if (std::isfinite(hi)) v = std::min(v, hi);
        }
        x[i] = v / scale_[i];
      }
    }
    const bool have_mult = sol_->has_multipliers && sol_->lambda.size() == m &&
                           sol_->z_lower_mult.size() == n && sol_->z_upper_mult.size() == n;
    if ((init_z || init_lambda) && !have_mult) return false;
    if (init_z) {
      for (Index i = 0; i < n; ++i) {
        z_L[i] = sol_->z_lower_mult[i] * scale_[i];
        z_U[i] = sol_->z_upper_mult[i] * scale_[i];
      }
    }
    if (init_lambda)
      for (Index r = 0; r < m; ++r) lambda[r] = sol_->lambda[r] * row_scale_[r];
    return true;
  }

  void Unscale(const Number* x) {
    for (Index i = 0; i < z_.size(); ++i) z_[i] = x[i] * scale_[i];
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
    return true;
  }
  bool eval_grad_f(Index n, const Number* x, bool new_x, Number* grad_f) override {
    if (!Update(x, new_x)) return false;
    for (Index i = 0; i < n; ++i) grad_f[i] = grad_[i] * scale_[i];
    return true;
  }
  bool eval_g(Index, const Number* x, bool new_x, Index m, Number* g) override {
    if (new_x || !cached_) Unscale(x);
    if (new_x) cached_ = false;
    ocp_->ConstraintValues(z_, g_);
    for (Index r = 0; r < m; ++r) g[r] = g_[r] / row_scale_[r];
    return true;
  }
  bool eval_jac_g(Index, const Number*, bool, Index, Index nele_jac, Index* iRow, Index* jCol,
                  Number* values) override {
    const auto& c = ocp_->constraints;
    if (values == nullptr) {
      for (Index e = 0; e < nele_jac; ++e) {
        iRow[e] = c.row[e];
        jCol[e] = c.col[e];
      }
    } else {
      for (Index e = 0; e < nele_jac; ++e)
        values[e] = c.value[e] * scale_[c.col[e]] / row_scale_[c.row[e]];
    }
    return true;
  }
  bool eval_h(Index, const Number* x, bool new_x, Number obj_factor, Index, const Number*, bool,
              Index nele_hess, Index* iRow, Index* jCol, Number* values) override {
    const auto& rows = ocp_->hessian_rows();
    const auto& cols = ocp_->hessian_cols();
    if (values == nullptr) {
      for (Index e = 0; e < nele_hess; ++e) {
        iRow[e] = rows[e];
        jCol[e] = cols[e];
      }
      return true;
    }
    if (!Update(x, new_x)) return false;
    for (Index e = 0; e < nele_hess; ++e)
      values[e] = obj_factor * hess_[e] * scale_[rows[e]] * scale_[cols[e]];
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
    sol_->z.resize(n);
    sol_->z_lower_mult.resize(n);
    sol_->z_upper_mult.resize(n);
    sol_->lambda.resize(m);
    for (Index i = 0; i < n; ++i) {
      sol_->z[i] = x[i] * scale_[i];
      sol_->z_lower_mult[i] = z_L[i] / scale_[i];
      sol_->z_upper_mult[i] = z_U[i] / scale_[i];
    }
    for (Index r = 0; r < m; ++r) sol_->lambda[r] = lambda[r] / row_scale_[r];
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
  Eigen::VectorXd scale_, row_scale_, z_, grad_, hess_, g_;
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
                  solution->lambda.size() == ocp.constraints.num_rows();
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
  if (!std::isfinite(solution->max_violation)) status = SolveStatus::kNumericalFailure;
  solution->status = status;
  return status;
}

}  // namespace softmpc
