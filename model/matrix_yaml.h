// YAML helpers shared by the learned models' files (model/residual_model.h,
// model/koopman_model.h): matrices as lists of rows at full precision, and a free-form
// provenance mapping (the fit's files, options and seeds) read and written verbatim.
#pragma once

#include <Eigen/Core>
#include <string>

#include "common/strict_reader.h"

namespace softmpc {

/// A matrix written as a list of rows (lists of numbers) at `key`; `cols` < 0: any width (the
/// first row's). Absent and not required: 0 × cols. Refused at its full key path otherwise.
Eigen::MatrixXd ReadYamlMatrix(StrictReader& r, const std::string& key, int cols, bool required);
/// "[a, b, c]" at full precision ({:.17g}).
std::string YamlList(const Eigen::Ref<const Eigen::VectorXd>& v);
/// Each row as "<indent>- [..]\n".
std::string YamlRows(const Eigen::Ref<const Eigen::MatrixXd>& m, const std::string& indent);
/// The mapping at `key` (optional) re-emitted as YAML text ("" if absent); refused unless a mapping.
std::string ReadYamlProvenance(StrictReader& r, const std::string& key);
/// `key:` followed by the provenance text indented by `indent` + 2 spaces ("" if it is empty).
std::string YamlProvenance(const std::string& provenance, const std::string& key,
                           const std::string& indent);

}  // namespace softmpc
