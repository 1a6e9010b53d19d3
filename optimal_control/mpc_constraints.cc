#include "optimal_control/mpc_constraints.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "model/actuation.h"

namespace softmpc {

bool MpcConstraintOptions::IsValid(int nq, std::string* why) const {
  auto fail = [&](const std::string& s) {
    if (why) *why = s;
    return false;
  };
  if (!(du_max_pa > 0)) return fail("du_max_pa must be > 0");
  if (pressure_limits != "hexagon" && pressure_limits != "box")
    return fail("pressure_limits must be 'hexagon' or 'box'");
  if (!(pressure_box_pa > 0)) return fail("pressure_box_pa must be > 0");
  if (pressure_steps != "quarter" && pressure_steps != "quarter_floor" && pressure_steps != "all")
    return fail("pressure_steps must be 'quarter', 'quarter_floor' or 'all'");
  if (rate_steps != "all" && rate_steps != "pressure_steps")
    return fail("rate_steps must be 'all' or 'pressure_steps'");
  if (rate_from != "applied" && rate_from != "nominal")
    return fail("rate_from must be 'applied' or 'nominal'");
  if (saturation != "line" && saturation != "radial")
    return fail("saturation must be 'line' or 'radial'");
  if (initial_box_q.size() != nq || initial_box_dq.size() != nq)
    return fail("initial_box_q_rad / initial_box_dq_radps need " + std::to_string(nq) + " entries");
  if ((initial_box_q.array() < 0).any() || (initial_box_dq.array() < 0).any())
    return fail("initial boxes must be ≥ 0");
  if (!(initial_box_pressure_pa >= 0)) return fail("initial_box_pressure_pa must be ≥ 0");
  return true;
}

MpcConstraintBuilder::MpcConstraintBuilder(const ArmModel& model, const OcpDims& dims,
                                           const MpcConstraintOptions& options)
    : dims_(dims), options_(options) {
  const int N = dims.horizon;
  if (options.pressure_steps == "all") num_pressure_steps_ = N;
  else if (options.pressure_steps == "quarter_floor") num_pressure_steps_ = std::max(1, N / 4);
  else num_pressure_steps_ = (N + 3) / 4;
  num_rate_steps_ = options.rate_steps == "all" ? N - 1 : std::min(N - 1, num_pressure_steps_);
  hexagon_ = options.pressure_limits == "hexagon";
  ActuationPolytope(model, &H_, &h_);
}

void MpcConstraintBuilder::SetJointSet(const Eigen::MatrixXd& A, const Eigen::VectorXd& b,
                                       double quadratic_weight, double linear_weight,
                                       bool terminal) {
  if (A.rows() > 0 && (A.cols() != dims_.nq || b.size() != A.rows()))
    throw std::invalid_argument("joint set: A must be rows × nq with b of rows entries");
  set_A_ = A;
  set_b_ = b;
  set_quadratic_ = quadratic_weight;
  set_linear_ = linear_weight;
  set_terminal_ = terminal;
}

void MpcConstraintBuilder::Build(const LinearModel& lm, const Eigen::Ref<const Eigen::VectorXd>& x_meas,
                                 const Eigen::Ref<const Eigen::VectorXd>& u_prev, Ocp* ocp,
                                 const Eigen::MatrixXd& B1, int delay_steps,
                                 const Eigen::MatrixXd& past,
                                 const Eigen::VectorXd* rate_reference) const {
  const bool delayed = B1.size() > 0;
  const int m = delay_steps;
  // Input u_j of the plan (j ≥ 0) or, for j < 0, the command applied −j steps ago.
  auto past_dot = [&](const Eigen::MatrixXd& M, int i, int j) {
    if (j == -1 || past.cols() < -j) return M.row(i).dot(u_prev);
    return M.row(i).dot(past.col(-j - 1));
  };
  const int N = dims_.horizon, nx = dims_.nx, nu = dims_.nu, nq = dims_.nq;
  auto& c = ocp->constraints;
  c.row.clear();
  c.col.clear();
  c.value.clear();
  const int n_rate = num_rate_steps_ * nu;
  const int n_hex = hexagon_ ? num_pressure_steps_ * static_cast<int>(H_.rows()) : 0;
  const int set_steps = set_terminal_ ? N + 1 : N;
  const int n_set = static_cast<int>(set_A_.rows()) * set_steps;
  const int rows = N * nx + n_rate + n_hex + n_set;
  c.lower.resize(rows);
  c.upper.resize(rows);
  c.soft_quadratic.setZero(rows);
  c.soft_linear.setZero(rows);
  auto add = [&](int r, int col, double v) {
    c.row.push_back(r);
    c.col.push_back(col);
    c.value.push_back(v);
  };
  int r = 0;
  for (int k = 0; k < N; ++k) {
    for (int i = 0; i < nx; ++i, ++r) {
      add(r, dims_.x_offset(k + 1) + i, 1.0);
      for (int j = 0; j < nx; ++j) add(r, dims_.x_offset(k) + j, -lm.Ad(i, j));
      double rhs = lm.wd[i];
      const int a = k - m;  // input acting through B_d
      if (a >= 0) {
        for (int j = 0; j < nu; ++j) add(r, dims_.u_offset(a) + j, -lm.Bd(i, j));
      } else {
        rhs += past_dot(lm.Bd, i, a);
      }
      if (delayed) {
        const int b = k - m - 1;  // input acting through B_1
        if (b >= 0) {
          for (int j = 0; j < nu; ++j) add(r, dims_.u_offset(b) + j, -B1(i, j));
        } else {
          rhs += past_dot(B1, i, b);
        }
      }
      c.lower[r] = c.upper[r] = rhs;
    }
  }
  for (int k = 1; k <= num_rate_steps_; ++k) {
    for (int i = 0; i < nu; ++i, ++r) {
      add(r, dims_.u_offset(k) + i, 1.0);
      add(r, dims_.u_offset(k - 1) + i, -1.0);
      c.lower[r] = -options_.du_max_pa;
      c.upper[r] = options_.du_max_pa;
    }
  }
  if (hexagon_) {
    for (int k = 0; k < num_pressure_steps_; ++k) {
      for (int i = 0; i < H_.rows(); ++i, ++r) {
        for (int j = 0; j < nu; ++j)
          if (H_(i, j) != 0.0) add(r, dims_.u_offset(k) + j, H_(i, j));
        c.lower[r] = -kInfinity;
        c.upper[r] = h_[i];
      }
    }
  }
  for (int k = 0; k < set_steps && n_set > 0; ++k) {
    for (int i = 0; i < set_A_.rows(); ++i, ++r) {
      for (int j = 0; j < nq; ++j)
        if (set_A_(i, j) != 0.0) add(r, dims_.x_offset(k) + j, set_A_(i, j));
      c.lower[r] = -kInfinity;
      c.upper[r] = set_b_[i];
      c.soft_quadratic[r] = 2.0 * set_quadratic_;  // ½ Z ξ² = E ξ²
      c.soft_linear[r] = set_linear_;
    }
  }
  // Bounds.
  ocp->z_lower.setConstant(-kInfinity);
  ocp->z_upper.setConstant(kInfinity);
  for (int i = 0; i < nx; ++i) {
    double box;
    if (i < nq) box = options_.initial_box_q[i];
    else if (i < 2 * nq) box = options_.initial_box_dq[i - nq];
    else box = options_.initial_box_pressure_pa;
    ocp->z_lower[i] = x_meas[i] - box;
    ocp->z_upper[i] = x_meas[i] + box;
  }
  const Eigen::Ref<const Eigen::VectorXd> u_rate =
      rate_reference ? Eigen::Ref<const Eigen::VectorXd>(*rate_reference) : u_prev;
  for (int i = 0; i < nu; ++i) {
    const int j = dims_.u_offset(0) + i;
    ocp->z_lower[j] = u_rate[i] - options_.du_max_pa;
    ocp->z_upper[j] = u_rate[i] + options_.du_max_pa;
  }
  if (!hexagon_) {
    for (int k = 0; k < num_pressure_steps_; ++k) {
      for (int i = 0; i < nu; ++i) {
        const int j = dims_.u_offset(k) + i;
        ocp->z_lower[j] = std::max(ocp->z_lower[j], -options_.pressure_box_pa);
        ocp->z_upper[j] = std::min(ocp->z_upper[j], options_.pressure_box_pa);
        // u_prev beyond the box by more than Δu_max: the nearest box face.
        if (ocp->z_lower[j] > ocp->z_upper[j]) {
          const double v = u_rate[i] > 0 ? options_.pressure_box_pa : -options_.pressure_box_pa;
          ocp->z_lower[j] = ocp->z_upper[j] = v;
        }
      }
    }
  }
  if (options_.terminal_zero_velocity) {
    for (int i = 0; i < nq; ++i) {
      const int j = dims_.x_offset(N) + nq + i;
      ocp->z_lower[j] = ocp->z_upper[j] = 0.0;
    }
  }
  ocp->u_prev = u_prev;
}

}  // namespace softmpc
