#include "model/matrix_yaml.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "common/config_error.h"

namespace softmpc {

Eigen::MatrixXd ReadYamlMatrix(StrictReader& r, const std::string& key, int cols, bool required) {
  if (required) r.RequireKey(key);
  const YAML::Node n = r.Raw(key);
  if (!n) return Eigen::MatrixXd(0, cols < 0 ? 0 : cols);
  if (!n.IsSequence()) r.Fail(key, "expected a list of rows (lists of numbers)");
  Eigen::MatrixXd m(static_cast<Eigen::Index>(n.size()), cols < 0 ? 0 : cols);
  for (std::size_t i = 0; i < n.size(); ++i) {
    const std::string path = fmt::format("{}[{}]", r.Path(key), i);
    if (!n[i].IsSequence())
      throw ConfigError(r.file(), path, "expected a list of numbers");
    if (i == 0 && cols < 0) m.resize(m.rows(), static_cast<Eigen::Index>(n[i].size()));
    if (static_cast<Eigen::Index>(n[i].size()) != m.cols())
      throw ConfigError(r.file(), path,
                        fmt::format("expected {} numbers, got {}", m.cols(), n[i].size()));
    for (std::size_t j = 0; j < n[i].size(); ++j)
      m(i, j) = r.Number(n[i][j], fmt::format("{}[{}]", path, j));
  }
  return m;
}

std::string YamlList(const Eigen::Ref<const Eigen::VectorXd>& v) {
  std::string s = "[";
  for (Eigen::Index i = 0; i < v.size(); ++i) s += fmt::format("{}{:.17g}", i ? ", " : "", v[i]);
  return s + "]";
}

std::string YamlRows(const Eigen::Ref<const Eigen::MatrixXd>& m, const std::string& indent) {
  std::string s;
  for (Eigen::Index i = 0; i < m.rows(); ++i)
    s += indent + "- " + YamlList(m.row(i).transpose()) + "\n";
  return s;
}

std::string ReadYamlProvenance(StrictReader& r, const std::string& key) {
  if (!r.Has(key)) return "";
  const YAML::Node fit = r.Raw(key);
  if (!fit.IsMap()) r.Fail(key, "expected a mapping (the fit's files, seeds and options)");
  YAML::Emitter e;
  e << fit;
  return e.c_str();
}

std::string YamlProvenance(const std::string& provenance, const std::string& key,
                           const std::string& indent) {
  if (provenance.empty()) return "";
  std::string s = indent + key + ":\n", line;
  for (char c : provenance + "\n") {
    if (c == '\n') {
      if (!line.empty()) s += indent + "  " + line + "\n";
      line.clear();
    } else {
      line += c;
    }
  }
  return s;
}

}  // namespace softmpc
