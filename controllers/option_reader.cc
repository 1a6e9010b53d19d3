#include "controllers/option_reader.h"

#include <cmath>
#include <fmt/format.h>

namespace softmpc {

void ThrowInvalid(const std::string& source, const std::string& why) {
  // "KEY must ...": KEY is a key path (letters, digits, '_', '.', '[', ']').
  const auto space = why.find(' ');
  const std::string key = why.substr(0, space);
  const bool named = space != std::string::npos && why.compare(space, 6, " must ") == 0 &&
                     !key.empty() && key.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789_.[]") ==
                                         std::string::npos;
  throw ConfigError(source, named ? key : "<options>", named ? why.substr(space + 1) : why);
}

bool Bounds::Contains(double v) const {
  return std::isfinite(v) && (open_lo ? v > lo : v >= lo) && (open_hi ? v < hi : v <= hi);
}

std::string Bounds::Describe() const {
  return fmt::format("in {}{:g}, {:g}{}", open_lo ? "(" : "[", lo, hi, open_hi ? ")" : "]");
}

OptionReader::OptionReader(const YAML::Node& node, std::string source, std::string prefix)
    : node_(node), source_(std::move(source)), prefix_(std::move(prefix)) {
  if (node_ && !node_.IsNull() && !node_.IsMap()) {
    throw ConfigError(source_, prefix_.empty() ? "<root>" : prefix_, "expected a map of options");
  }
}

std::string OptionReader::Path(const std::string& key) const {
  return prefix_.empty() ? key : prefix_ + "." + key;
}

void OptionReader::Fail(const std::string& key, const std::string& why) const {
  throw ConfigError(source_, Path(key), why);
}

bool OptionReader::Has(const std::string& key) const {
  return node_ && node_.IsMap() && node_[key];
}

bool OptionReader::Take(const std::string& key) {
  asked_.insert(key);
  if (!Has(key)) return false;
  used_.insert(key);
  return true;
}

namespace {
template <typename T>
T As(const OptionReader& r, const YAML::Node& n, const std::string& key, const char* what) {
  if (!n.IsScalar()) r.Fail(key, std::string("expected ") + what);
  try {
    return n.as<T>();
  } catch (const YAML::Exception&) {
    r.Fail(key, std::string("expected ") + what + ", got '" + n.Scalar() + "'");
  }
}
}  // namespace

void OptionReader::Read(const std::string& key, double* out) {
  if (!Take(key)) return;
  const double v = As<double>(*this, node_[key], key, "a number");
  if (!std::isfinite(v)) Fail(key, "expected a finite number");
  *out = v;
}

void OptionReader::Read(const std::string& key, int* out) {
  if (!Take(key)) return;
  *out = As<int>(*this, node_[key], key, "an integer");
}

void OptionReader::Read(const std::string& key, double* out, const Bounds& bounds) {
  double v = *out;
  if (!Has(key)) {
    asked_.insert(key);
    return;
  }
  Read(key, &v);
  if (!bounds.Contains(v)) Fail(key, fmt::format("expected a number {}, got {:g}", bounds.Describe(), v));
  *out = v;
}

void OptionReader::Read(const std::string& key, int* out, int lo, int hi) {
  int v = *out;
  if (!Has(key)) {
    asked_.insert(key);
    return;
  }
  Read(key, &v);
  if (v < lo || v > hi) Fail(key, fmt::format("expected an integer in [{}, {}], got {}", lo, hi, v));
  *out = v;
}

void OptionReader::Read(const std::string& key, bool* out) {
  if (!Take(key)) return;
  *out = As<bool>(*this, node_[key], key, "true or false");
}

void OptionReader::Read(const std::string& key, std::string* out) {
  if (!Take(key)) return;
  *out = As<std::string>(*this, node_[key], key, "a string");
}

void OptionReader::ReadChoice(const std::string& key, const std::vector<std::string>& allowed,
                              std::string* out) {
  asked_.insert(key);
  if (!Has(key)) return;
  std::string v;
  Read(key, &v);
  for (const auto& a : allowed) {
    if (a == v) {
      *out = v;
      return;
    }
  }
  std::string list;
  for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
  Fail(key, "expected one of {" + list + "}, got '" + v + "'");
}

void OptionReader::Read(const std::string& key, Eigen::VectorXd* out, int size, bool allow_scalar) {
  if (!Take(key)) return;
  const YAML::Node n = node_[key];
  if (n.IsScalar() && allow_scalar && size >= 0) {
    const double v = As<double>(*this, n, key, "a number or a list of numbers");
    if (!std::isfinite(v)) Fail(key, "expected finite numbers");
    out->setConstant(size, v);
    return;
  }
  if (!n.IsSequence()) Fail(key, "expected a list of numbers");
  if (size >= 0 && static_cast<int>(n.size()) != size) {
    Fail(key, "expected a list of " + std::to_string(size) + " numbers, got " +
                  std::to_string(n.size()));
  }
  out->resize(static_cast<int>(n.size()));
  for (std::size_t i = 0; i < n.size(); ++i) {
    const double v = As<double>(*this, n[i], key, "a list of numbers");
    if (!std::isfinite(v)) Fail(key, "expected finite numbers");
    (*out)[static_cast<int>(i)] = v;
  }
}

void OptionReader::Read(const std::string& key, Eigen::VectorXd* out, int size, bool allow_scalar,
                        const Bounds& bounds) {
  if (!Has(key)) {
    asked_.insert(key);
    return;
  }
  Eigen::VectorXd v;
  Read(key, &v, size, allow_scalar);
  for (int i = 0; i < v.size(); ++i) {
    if (!bounds.Contains(v[i])) {
      Fail(key, fmt::format("expected every entry {}, got {:g} (entry {})", bounds.Describe(), v[i],
                            i));
    }
  }
  *out = v;
}

void OptionReader::Read(const std::string& key, Eigen::Vector3d* out) {
  asked_.insert(key);
  if (!Has(key)) return;
  Eigen::VectorXd v;
  Read(key, &v, 3);
  *out = v;
}

OptionReader OptionReader::Child(const std::string& key) {
  Take(key);
  return OptionReader(Has(key) ? node_[key] : YAML::Node(), source_, Path(key));
}

YAML::Node OptionReader::Raw(const std::string& key) {
  if (!Take(key)) return YAML::Node();
  return node_[key];
}

void OptionReader::Finish() const {
  if (!node_ || !node_.IsMap()) return;
  for (const auto& kv : node_) {
    const std::string key = kv.first.as<std::string>();
    if (!used_.count(key)) {
      std::string list;
      for (const auto& a : asked_) list += (list.empty() ? "" : ", ") + a;
      Fail(key, "unknown key; expected one of {" + list + "}");
    }
  }
}

}  // namespace softmpc
