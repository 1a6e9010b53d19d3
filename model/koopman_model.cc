#include "model/koopman_model.h"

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

int KoopmanDictionary::num_features() const {
  if (features == "polynomial") return static_cast<int>(monomials.size());
  if (features == "rbf") return static_cast<int>(centres.rows());
  return 0;
}

int KoopmanDictionary::delay_q_index(int j) const {
  return q_index() + nq + (pressures ? nu : 0) + j * nq;
}

int KoopmanDictionary::delay_u_index(int j) const {
  return q_index() + nq + (pressures ? nu : 0) + delays * nq + j * nu;
}

int KoopmanDictionary::feature_index() const { return delay_u_index(delays); }

int KoopmanDictionary::size() const { return feature_index() + num_features(); }

bool KoopmanDictionary::IsValid(std::string* why) const {
  if (nq < 1 || nu < 1) return *why = "nq and nu must be >= 1", false;
  if (delays < 0 || delays > 50) return *why = "delays must be in [0, 50]", false;
  if (features != "none" && features != "polynomial" && features != "rbf")
    return *why = "features must be none, polynomial or rbf", false;
  if (features != "none") {
    if (q_offset.size() != nq || q_scale.size() != nq)
      return *why = fmt::format("q_offset and q_scale must have nq = {} entries", nq), false;
    if (!q_offset.allFinite() || !(q_scale.array() > 0).all() || !q_scale.allFinite())
      return *why = "q_scale must be finite and > 0 (q_offset finite)", false;
  }
  if (features == "polynomial")
    for (const auto& m : monomials)
      for (int i : m)
        if (m.size() < 2 || i < 0 || i >= nq)
          return *why = "monomials must have >= 2 indices in [0, nq)", false;
  if (features == "rbf") {
    if (centres.cols() != nq || centres.rows() < 1 || !centres.allFinite())
      return *why = fmt::format("centres must be a finite k × {} matrix, k >= 1", nq), false;
    if (!(rbf_width > 0) || !std::isfinite(rbf_width)) return *why = "rbf_width must be > 0", false;
  }
  return true;
}

void KoopmanDictionary::Lift(const Eigen::Ref<const Eigen::VectorXd>& q,
                             const Eigen::Ref<const Eigen::VectorXd>& p,
                             const Eigen::Ref<const Eigen::MatrixXd>& past_q,
                             const Eigen::Ref<const Eigen::MatrixXd>& past_u,
                             Eigen::Ref<Eigen::VectorXd> z) const {
  if (constant) z[0] = 1.0;
  z.segment(q_index(), nq) = q;
  if (pressures) z.segment(pressure_index(), nu) = p;
  for (int j = 0; j < delays; ++j) {
    z.segment(delay_q_index(j), nq) = past_q.col(j);
    z.segment(delay_u_index(j), nu) = past_u.col(j);
  }
  const int f0 = feature_index();
  if (features == "polynomial") {
    for (std::size_t k = 0; k < monomials.size(); ++k) {
      double v = 1.0;
      for (int i : monomials[k]) v *= (q[i] - q_offset[i]) / q_scale[i];
      z[f0 + static_cast<int>(k)] = v;
    }
  } else if (features == "rbf") {
    const double c = -0.5 / (rbf_width * rbf_width);
    for (Eigen::Index k = 0; k < centres.rows(); ++k) {
      double d2 = 0;
      for (int i = 0; i < nq; ++i) {
        const double e = (q[i] - q_offset[i]) / q_scale[i] - centres(k, i);
        d2 += e * e;
      }
      z[f0 + static_cast<int>(k)] = std::exp(c * d2);
    }
  }
}

bool KoopmanModel::IsValid(std::string* why) const {
  if (!dictionary.IsValid(why)) return false;
  const int n = nz(), nu = dictionary.nu;
  if (!(dt_s > 0) || !std::isfinite(dt_s)) return *why = "dt_s must be > 0", false;
  if (A.rows() != n || A.cols() != n) return *why = fmt::format("A must be {0} × {0}", n), false;
  if (B.rows() != n || B.cols() != nu) return *why = fmt::format("B must be {} × {}", n, nu), false;
  if (C.rows() != 3 || C.cols() != n) return *why = fmt::format("C must be 3 × {}", n), false;
  if (!A.allFinite() || !B.allFinite() || !C.allFinite())
    return *why = "A, B and C must be finite", false;
  return true;
}

KoopmanModel LoadKoopmanModel(const std::string& file) {
  const YAML::Node root = LoadYamlFile(file);
  StrictReader top(root, file);
  top.RequireKey("koopman");
  StrictReader r = top.Child("koopman");
  KoopmanModel m;
  KoopmanDictionary& d = m.dictionary;
  r.Require("dt_s", &m.dt_s, Positive(100.0));
  StrictReader dr = r.Child("dictionary");
  dr.Require("nq", &d.nq, 1, 1000);
  dr.Require("nu", &d.nu, 1, 1000);
  dr.Read("constant", &d.constant);
  dr.Read("pressures", &d.pressures);
  dr.Read("delays", &d.delays, 0, 50);
  dr.ReadChoice("features", {"none", "polynomial", "rbf"}, &d.features);
  if (d.features != "none") {
    dr.Require("q_offset", &d.q_offset, d.nq);
    dr.Require("q_scale", &d.q_scale, d.nq, false, Bounds{0.0, 1e12, true, false});
  }
  if (d.features == "polynomial") {
    const Eigen::MatrixXd mono = ReadYamlMatrix(dr, "monomials", -1, true);
    for (Eigen::Index k = 0; k < mono.rows(); ++k) {
      std::vector<int> e;
      for (Eigen::Index j = 0; j < mono.cols(); ++j)
        if (mono(k, j) >= 0) e.push_back(static_cast<int>(mono(k, j)));  // −1 pads
      d.monomials.push_back(e);
    }
  } else if (d.features == "rbf") {
    d.centres = ReadYamlMatrix(dr, "centres", d.nq, true);
    dr.Require("rbf_width", &d.rbf_width, Positive(1e6));
  }
  dr.Finish();
  const int n = d.size();
  m.A = ReadYamlMatrix(r, "A", n, true);
  m.B = ReadYamlMatrix(r, "B", d.nu, true);
  m.C = ReadYamlMatrix(r, "C", n, true);
  m.provenance_yaml = ReadYamlProvenance(r, "fit");
  r.Finish();
  top.Finish();
  std::string why;
  if (!m.IsValid(&why)) ThrowInvalid(file, "koopman." + why);
  return m;
}

void SaveKoopmanModel(const KoopmanModel& m, const std::string& file) {
  const KoopmanDictionary& d = m.dictionary;
  std::string s;
  s += "# Lifted linear (Koopman / EDMD) model of the arm (model/koopman_model.h):\n";
  s += "# z_{k+1} = A z_k + B u_k, tip_k = C z_k, z = [1; q; C p_meas; q delays; u delays; "
       "features of q].\n";
  s += "koopman:\n";
  s += fmt::format("  dt_s: {:.17g}\n", m.dt_s);
  s += "  dictionary:\n";
  s += fmt::format("    nq: {}\n    nu: {}\n    constant: {}\n    pressures: {}\n    delays: {}\n"
                   "    features: {}\n",
                   d.nq, d.nu, d.constant, d.pressures, d.delays, d.features);
  if (d.features != "none") {
    s += "    q_offset: " + YamlList(d.q_offset) + "\n";
    s += "    q_scale: " + YamlList(d.q_scale) + "\n";
  }
  if (d.features == "polynomial") {
    std::size_t width = 0;
    for (const auto& e : d.monomials) width = std::max(width, e.size());
    Eigen::MatrixXd mono = Eigen::MatrixXd::Constant(d.monomials.size(), width, -1);
    for (std::size_t k = 0; k < d.monomials.size(); ++k)
      for (std::size_t j = 0; j < d.monomials[k].size(); ++j) mono(k, j) = d.monomials[k][j];
    s += "    monomials:  # indices into q, padded with -1\n" + YamlRows(mono, "      ");
  } else if (d.features == "rbf") {
    s += "    centres:\n" + YamlRows(d.centres, "      ");
    s += fmt::format("    rbf_width: {:.17g}\n", d.rbf_width);
  }
  s += "  A:\n" + YamlRows(m.A, "    ");
  s += "  B:\n" + YamlRows(m.B, "    ");
  s += "  C:\n" + YamlRows(m.C, "    ");
  s += YamlProvenance(m.provenance_yaml, "fit", "  ");
  std::ofstream out(file);
  out << s;
  if (!out) throw std::runtime_error("could not write " + file);
}

}  // namespace softmpc
