#include "model/residual_model.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <stdexcept>

#include "common/config_error.h"
#include "common/config_file.h"
#include "common/strict_reader.h"
#include "model/matrix_yaml.h"

namespace softmpc {

std::vector<std::vector<int>> AllMonomials(int n, int degree) {
  std::vector<std::vector<int>> out{{}};
  std::vector<std::vector<int>> last{{}};
  for (int d = 1; d <= degree; ++d) {
    std::vector<std::vector<int>> next;
    for (const auto& m : last) {
      for (int i = m.empty() ? 0 : m.back(); i < n; ++i) {
        std::vector<int> e = m;
        e.push_back(i);
        next.push_back(e);
      }
    }
    out.insert(out.end(), next.begin(), next.end());
    last = std::move(next);
  }
  return out;
}

ResidualModel::ResidualModel(int nq, int nu, ResidualFeatures features,
                             Eigen::VectorXd input_offset, Eigen::VectorXd input_scale,
                             Eigen::MatrixXd weights, Eigen::VectorXd std_nm)
    : nq_(nq),
      nu_(nu),
      features_(std::move(features)),
      input_offset_(std::move(input_offset)),
      input_scale_(std::move(input_scale)),
      weights_(std::move(weights)),
      std_nm_(std::move(std_nm)) {
  if (nq <= 0 || nu < 0) throw std::invalid_argument("residual: nq must be > 0 and nu >= 0");
  const int nz = 2 * nq + nu;
  if (features_.type != "polynomial" && features_.type != "fourier")
    throw std::invalid_argument("residual: features.type must be polynomial or fourier");
  if (features_.type == "polynomial") {
    for (const auto& m : features_.monomials)
      for (int i : m)
        if (i < 0 || i >= nz)
          throw std::invalid_argument(fmt::format(
              "residual: features.monomials: input index {} outside [0, {})", i, nz));
  } else {
    if (features_.omega.cols() != nz)
      throw std::invalid_argument(fmt::format(
          "residual: features.omega has {} columns, expected 2 nq + nu = {}", features_.omega.cols(), nz));
    if (features_.phase.size() != features_.omega.rows())
      throw std::invalid_argument("residual: features.phase must have one entry per row of omega");
  }
  if (input_offset_.size() != nz || input_scale_.size() != nz)
    throw std::invalid_argument(fmt::format(
        "residual: input_offset and input_scale must have 2 nq + nu = {} entries", nz));
  if (!(input_scale_.array() > 0).all() || !input_scale_.allFinite())
    throw std::invalid_argument("residual: input_scale must be > 0");
  if (weights_.rows() != nq || weights_.cols() != features_.size())
    throw std::invalid_argument(fmt::format(
        "residual: weights must be nq × features = {} × {}, got {} × {}", nq, features_.size(),
        weights_.rows(), weights_.cols()));
  if (std_nm_.size() != nq) throw std::invalid_argument("residual: std_nm must have nq entries");
}

ResidualModel ResidualModel::Zero(int nq, int nu) {
  ResidualFeatures f;
  f.monomials = {{}};
  const int nz = 2 * nq + nu;
  return ResidualModel(nq, nu, f, Eigen::VectorXd::Zero(nz), Eigen::VectorXd::Ones(nz),
                       Eigen::MatrixXd::Zero(nq, 1), Eigen::VectorXd::Zero(nq));
}

ResidualWorkspace ResidualModel::MakeWorkspace() const {
  ResidualWorkspace ws;
  ws.z.setZero(nz());
  ws.phi.setZero(num_features());
  ws.dphi.setZero(num_features(), nz());
  return ws;
}

void ResidualModel::Features(const Eigen::Ref<const Eigen::VectorXd>& x, ResidualWorkspace& ws,
                             bool with_jacobian) const {
  const int nf = num_features(), n = nz();
  if (ws.z.size() != n) ws.z.resize(n);
  if (ws.phi.size() != nf) ws.phi.resize(nf);
  if (with_jacobian && (ws.dphi.rows() != nf || ws.dphi.cols() != n)) ws.dphi.resize(nf, n);
  ws.z = (x - input_offset_).cwiseQuotient(input_scale_);
  if (features_.type == "fourier") {
    const double a = std::sqrt(2.0 / nf);
    for (int k = 0; k < nf; ++k) {
      const double arg = features_.omega.row(k).dot(ws.z) + features_.phase[k];
      ws.phi[k] = a * std::cos(arg);
      if (with_jacobian) ws.dphi.row(k) = (-a * std::sin(arg)) * features_.omega.row(k);
    }
    return;
  }
  for (int k = 0; k < nf; ++k) {
    const auto& m = features_.monomials[k];
    double v = 1;
    for (int i : m) v *= ws.z[i];
    ws.phi[k] = v;
    if (!with_jacobian) continue;
    ws.dphi.row(k).setZero();
    // ∂/∂z_i of the product: the product of the other factors, summed over the factors z_i.
    for (size_t j = 0; j < m.size(); ++j) {
      double p = 1;
      for (size_t l = 0; l < m.size(); ++l)
        if (l != j) p *= ws.z[m[l]];
      ws.dphi(k, m[j]) += p;
    }
  }
}

void ResidualModel::Evaluate(const Eigen::Ref<const Eigen::VectorXd>& q,
                             const Eigen::Ref<const Eigen::VectorXd>& dq,
                             const Eigen::Ref<const Eigen::VectorXd>& u, ResidualWorkspace& ws,
                             Eigen::Ref<Eigen::VectorXd> r, Eigen::MatrixXd* dr_dq,
                             Eigen::MatrixXd* dr_ddq, Eigen::MatrixXd* dr_du) const {
  const int n = nz();
  if (ws.z.size() != n) ws.z.resize(n);
  // x = [q; q̇; u] assembled in z, then scaled in place by Features' first line (aliasing-safe:
  // element-wise).
  Eigen::VectorXd& x = ws.z;
  x.head(nq_) = q;
  x.segment(nq_, nq_) = dq;
  x.tail(nu_) = u;
  const bool jac = dr_dq || dr_ddq || dr_du;
  Features(x, ws, jac);
  r.noalias() = weights_ * ws.phi;
  if (!jac) return;
  // ∂r/∂x = W (∂φ/∂z) diag(1/scale), one block at a time.
  auto block = [&](Eigen::MatrixXd* out, int begin, int cols) {
    if (!out) return;
    if (out->rows() != nq_ || out->cols() != cols) out->resize(nq_, cols);
    out->noalias() = weights_ * ws.dphi.middleCols(begin, cols);
    for (int j = 0; j < cols; ++j) out->col(j) /= input_scale_[begin + j];
  };
  block(dr_dq, 0, nq_);
  block(dr_ddq, nq_, nq_);
  block(dr_du, 2 * nq_, nu_);
}


ResidualModel LoadResidualModel(const std::filesystem::path& file) {
  const std::string source = file.string();
  const YAML::Node root = LoadYamlFile(file);
  StrictReader top(root, source);
  top.RequireKey("residual");
  StrictReader r = top.Child("residual");
  int nq = 0, nu = 0;
  r.Require("nq", &nq, 1, 1000);
  r.Require("nu", &nu, 0, 1000);
  const int nz = 2 * nq + nu;
  ResidualFeatures f;
  r.RequireKey("features");
  StrictReader fr = r.Child("features");
  fr.Require("type", &f.type);
  if (f.type == "polynomial") {
    fr.RequireKey("monomials");
    const YAML::Node m = fr.Raw("monomials");
    if (!m.IsSequence()) fr.Fail("monomials", "expected a list of lists of input indices");
    for (std::size_t k = 0; k < m.size(); ++k) {
      const std::string path = fmt::format("{}[{}]", fr.Path("monomials"), k);
      if (!m[k].IsSequence()) throw ConfigError(source, path, "expected a list of input indices");
      std::vector<int> e;
      for (std::size_t j = 0; j < m[k].size(); ++j) {
        const double v = fr.Number(m[k][j], fmt::format("{}[{}]", path, j));
        if (v != std::floor(v) || v < 0 || v >= nz)
          throw ConfigError(source, fmt::format("{}[{}]", path, j),
                            fmt::format("expected an input index in [0, {}), got {}", nz,
                                        FormatNumber(v)));
        e.push_back(static_cast<int>(v));
      }
      f.monomials.push_back(e);
    }
    if (f.monomials.empty()) fr.Fail("monomials", "expected at least one monomial");
  } else if (f.type == "fourier") {
    f.omega = ReadYamlMatrix(fr, "omega", nz, true);
    if (f.omega.rows() == 0) fr.Fail("omega", "expected at least one row");
    fr.Require("phase", &f.phase, static_cast<int>(f.omega.rows()));
  } else {
    fr.Fail("type", UnknownValueMessage(f.type, {"polynomial", "fourier"}));
  }
  fr.Finish();
  Eigen::VectorXd offset, scale, std_nm;
  r.Require("input_offset", &offset, nz);
  r.Require("input_scale", &scale, nz, false, Bounds{0.0, 1e12, true, false});
  const Eigen::MatrixXd weights = ReadYamlMatrix(r, "weights", f.size(), true);
  if (weights.rows() != nq)
    r.Fail("weights", fmt::format("expected nq = {} rows, got {}", nq, weights.rows()));
  r.Require("std_nm", &std_nm, nq, false, NonNegative(1e6));
  const std::string provenance = ReadYamlProvenance(r, "fit");
  r.Finish();
  top.Finish();
  ResidualModel model(nq, nu, f, offset, scale, weights, std_nm);
  model.provenance_yaml = provenance;
  return model;
}

std::string ResidualModelYaml(const ResidualModel& m) {
  const auto list = [](const Eigen::Ref<const Eigen::VectorXd>& v) { return YamlList(v); };
  std::string s;
  s += "# Learned residual generalised force r(q, dq, u) = W phi((x - input_offset) / input_scale),\n";
  s += "# x = [q; dq; u] (rad, rad/s, pseudo-pressures Pa), r in N m per curvature coordinate;\n";
  s += "# std_nm: the residual std per coordinate (model/residual_model.h).\n";
  s += "residual:\n";
  s += fmt::format("  nq: {}\n  nu: {}\n", m.nq(), m.nu());
  const ResidualFeatures& f = m.features();
  s += "  features:\n";
  s += fmt::format("    type: {}\n", f.type);
  if (f.type == "polynomial") {
    s += "    monomials: [";
    for (size_t k = 0; k < f.monomials.size(); ++k) {
      s += k ? ", [" : "[";
      for (size_t j = 0; j < f.monomials[k].size(); ++j)
        s += (j ? ", " : "") + std::to_string(f.monomials[k][j]);
      s += "]";
    }
    s += "]\n";
  } else {
    s += "    omega:\n" + YamlRows(f.omega, "      ");
    s += "    phase: " + list(f.phase) + "\n";
  }
  s += "  input_offset: " + list(m.input_offset()) + "\n";
  s += "  input_scale: " + list(m.input_scale()) + "\n";
  s += "  weights:\n" + YamlRows(m.weights(), "    ");
  s += "  std_nm: " + list(m.std_nm()) + "\n";
  s += YamlProvenance(m.provenance_yaml, "fit", "  ");
  return s;
}

void SaveResidualModel(const ResidualModel& model, const std::filesystem::path& file) {
  std::ofstream out(file);
  out << ResidualModelYaml(model);
  if (!out) throw std::runtime_error("could not write " + file.string());
}

Eigen::VectorXd QuadraticFeatures(const Eigen::Ref<const Eigen::VectorXd>& q) {
  const Eigen::Index n = q.size();
  Eigen::VectorXd f((n + 1) * (n + 2) / 2);
  Eigen::Index k = 0;
  f[k++] = 1;
  for (Eigen::Index i = 0; i < n; ++i) f[k++] = q[i];
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = i; j < n; ++j) f[k++] = q[i] * q[j];
  return f;
}

}  // namespace softmpc
