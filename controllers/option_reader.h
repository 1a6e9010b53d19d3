// Strict reading of controller option YAML: every key is optional (the in-class default stays),
// but a key the options struct does not know, or a value of the wrong type or size, throws
// ConfigError(source, dotted key, what was expected).
#pragma once

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <set>
#include <string>
#include <vector>

#include "model/arm_model.h"

namespace softmpc {

/// Admissible values of a number: [lo, hi], an end open where `open_lo` / `open_hi`. Option
/// readers give every number physical bounds, so a typo (a horizon of 10000, a period of 1e9 s)
/// is refused at its key instead of failing later with a bare allocation or solver error.
struct Bounds {
  double lo = 0, hi = 0;
  bool open_lo = false, open_hi = false;
  bool Contains(double v) const;
  std::string Describe() const;  ///< e.g. "in (0, 10]"
};
/// (0, hi]
inline Bounds Positive(double hi) { return {0.0, hi, true, false}; }
/// [0, hi]
inline Bounds NonNegative(double hi) { return {0.0, hi, false, false}; }

/// Throws ConfigError for an IsValid message of the form "KEY must ..." (the convention of the
/// options' IsValid), at KEY; at the options as a whole ("<options>") if it names none.
[[noreturn]] void ThrowInvalid(const std::string& source, const std::string& why);

class OptionReader {
 public:
  /// `node` may be null/undefined (then every Read keeps its default); otherwise it must be a map.
  OptionReader(const YAML::Node& node, std::string source, std::string prefix = "");

  bool Has(const std::string& key) const;
  void Read(const std::string& key, double* out);
  void Read(const std::string& key, int* out);
  /// A number (an integer) that must lie inside `bounds` ([lo, hi]).
  void Read(const std::string& key, double* out, const Bounds& bounds);
  void Read(const std::string& key, int* out, int lo, int hi);
  void Read(const std::string& key, bool* out);
  void Read(const std::string& key, std::string* out);
  /// A string that must be one of `allowed`.
  void ReadChoice(const std::string& key, const std::vector<std::string>& allowed, std::string* out);
  /// A list of numbers; if `size` ≥ 0 its length must be `size`. A scalar is broadcast when
  /// `size` ≥ 0 and `allow_scalar`.
  void Read(const std::string& key, Eigen::VectorXd* out, int size = -1, bool allow_scalar = false);
  /// The same with every entry inside `bounds`.
  void Read(const std::string& key, Eigen::VectorXd* out, int size, bool allow_scalar,
            const Bounds& bounds);
  void Read(const std::string& key, Eigen::Vector3d* out);
  /// A nested map (possibly absent); its keys are checked when the child's Finish() runs.
  OptionReader Child(const std::string& key);
  /// The raw node of a key (marks it used); undefined if absent.
  YAML::Node Raw(const std::string& key);

  /// Throws ConfigError for the first key that no Read/Child/Raw asked for.
  void Finish() const;

  [[noreturn]] void Fail(const std::string& key, const std::string& why) const;
  const std::string& source() const { return source_; }
  std::string Path(const std::string& key) const;

 private:
  YAML::Node node_;
  std::string source_, prefix_;
  bool Take(const std::string& key);
  std::set<std::string> used_, asked_;
};

}  // namespace softmpc
