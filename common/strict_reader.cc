// The shared checks and messages (Bounds, unknown keys and values, IsValid texts) and
// StrictReader, the YAML mapping reader built on them.
#include "common/strict_reader.h"

#include <fmt/format.h>

#include <cctype>
#include <cmath>
#include <iostream>
#include <iterator>
#include <utility>

namespace softmpc {

// ---- Checks and messages ----

bool Bounds::Contains(double v) const {
  return std::isfinite(v) && (open_lo ? v > lo : v >= lo) && (open_hi ? v < hi : v <= hi);
}

std::string Bounds::Describe() const {
  if (std::isinf(hi)) return fmt::format("{} {:g}", open_lo ? ">" : ">=", lo);
  return fmt::format("in {}{:g}, {:g}{}", open_lo ? "(" : "[", lo, hi, open_hi ? ")" : "]");
}

std::string Bounds::Refusal(double v) const {
  if (std::isinf(hi)) return fmt::format("must be {}, got {:g}", Describe(), v);
  return fmt::format("expected a number {}, got {:g}", Describe(), v);
}

std::string FormatNumber(double v) { return fmt::format("{:g}", v); }

std::string IntegerRefusal(long long v, long long lo, long long hi) {
  if (hi == std::numeric_limits<int>::max()) return fmt::format("must be >= {}, got {}", lo, v);
  return fmt::format("expected an integer in [{}, {}], got {}", lo, hi, v);
}

std::string JoinList(const std::vector<std::string>& items) {
  std::string list;
  for (const auto& a : items) list += (list.empty() ? "" : ", ") + a;
  return list;
}

std::string UnknownKeyMessage(const std::set<std::string>& allowed) {
  return "unknown key (allowed: " + JoinList({allowed.begin(), allowed.end()}) + ")";
}

namespace {

// Unit suffixes of keys: the SI ones the project writes, and other units a user may reach for.
struct UnitSuffix {
  const char* suffix;
  const char* unit;
};
constexpr UnitSuffix kUnitSuffixes[] = {
    {"_nms_per_rad", "N m s/rad"},
    {"_nms_per_deg", "N m s/deg"},
    {"_nm_per_rad", "N m/rad"},
    {"_nm_per_deg", "N m/deg"},
    {"_nm_per_pa", "N m/Pa"},
    {"_nm_per_kpa", "N m/kPa"},
    {"_nm_per_bar", "N m/bar"},
    {"_radps", "rad/s"},
    {"_degps", "deg/s"},
    {"_mbar", "mbar"},
    {"_kpa", "kPa"},
    {"_mpa", "MPa"},
    {"_bar", "bar"},
    {"_psi", "psi"},
    {"_pa", "Pa"},
    {"_khz", "kHz"},
    {"_hz", "Hz"},
    {"_rad", "rad"},
    {"_deg", "deg"},
    {"_kg", "kg"},
    {"_g", "g"},
    {"_mm", "mm"},
    {"_cm", "cm"},
    {"_um", "um"},
    {"_ms", "ms"},
    {"_us", "us"},
    {"_min", "min"},
    {"_nm", "N m"},
    {"_m", "m"},
    {"_s", "s"},
};

// The key's stem and the index of its unit suffix (the longest that matches; -1: none).
std::pair<std::string, int> SplitUnit(std::string key) {
  for (char& c : key) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  int best = -1;
  std::size_t best_len = 0;
  for (int i = 0; i < static_cast<int>(std::size(kUnitSuffixes)); ++i) {
    const std::string suffix = kUnitSuffixes[i].suffix;
    if (key.size() > suffix.size() && suffix.size() > best_len &&
        key.compare(key.size() - suffix.size(), suffix.size(), suffix) == 0)
      best = i, best_len = suffix.size();
  }
  return {key.substr(0, key.size() - best_len), best};
}

}  // namespace

std::string UnknownKeyMessage(const std::string& key, const std::set<std::string>& allowed) {
  std::string message = UnknownKeyMessage(allowed);
  const auto [stem, unit] = SplitUnit(key);
  if (unit < 0) return message;
  for (const std::string& a : allowed) {
    const auto [a_stem, a_unit] = SplitUnit(a);
    if (a_unit < 0 || a_stem != stem || a_unit == unit) continue;
    return message + fmt::format("; keys carry their unit: write '{}' ({}), not '{}' ({})", a,
                                 kUnitSuffixes[a_unit].unit, key, kUnitSuffixes[unit].unit);
  }
  return message;
}

std::string UnknownValueMessage(const std::string& value, const std::vector<std::string>& allowed) {
  return fmt::format("unknown value '{}' (expected one of: {})", value, JoinList(allowed));
}

std::string TypeRefusal(const std::string& what, const std::string& got) {
  return "expected " + what + (got.empty() ? "" : ", got " + got);
}

std::string Vector3Message(const std::string& got) {
  return TypeRefusal("a list of 3 numbers [x, y, z]", got);
}

bool SplitInvalid(const std::string& why, std::string* key, std::string* rest) {
  const auto space = why.find(' ');
  const std::string k = why.substr(0, space);
  const bool named =
      space != std::string::npos && why.compare(space, 6, " must ") == 0 && !k.empty() &&
      k.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_.[]") == std::string::npos;
  if (!named) return false;
  *key = k;
  *rest = why.substr(space + 1);
  return true;
}

void ThrowInvalid(const std::string& source, const std::string& why) {
  std::string key, rest;
  if (SplitInvalid(why, &key, &rest)) throw ConfigError(source, key, rest);
  throw ConfigError(source, "<options>", why);
}

// ---- StrictReader ----

StrictReader::StrictReader(const YAML::Node& node, std::string file, std::string path)
    : node_(node), file_(std::move(file)), path_(std::move(path)) {
  if (node_ && !node_.IsNull() && !node_.IsMap()) FailHere("expected a mapping");
}

void StrictReader::Fail(const std::string& key, const std::string& why) const {
  throw ConfigError(file_, Path(key), why);
}

void StrictReader::FailHere(const std::string& why) const { throw ConfigError(file_, path_, why); }

bool StrictReader::Has(const std::string& key) const {
  return node_ && node_.IsMap() && Get(key);
}

YAML::Node StrictReader::Get(const std::string& key) const {
  const YAML::Node& map = node_;  // a const view adds no keys
  return map[key];
}

bool StrictReader::Take(const std::string& key) {
  asked_.insert(key);
  if (!Has(key)) return false;
  used_.insert(key);
  return true;
}

void StrictReader::Allow(const std::set<std::string>& keys,
                         const std::set<std::string>& deprecated) {
  asked_.insert(keys.begin(), keys.end());
  if (!node_ || !node_.IsMap()) {
    if (!node_ || node_.IsNull()) return;
    FailHere("expected a mapping");
  }
  for (const auto& kv : node_) {
    const std::string key = kv.first.as<std::string>();
    if (!keys.count(key) && !deprecated.count(key)) Fail(key, UnknownKeyMessage(key, keys));
  }
}

std::string StrictReader::Spelling(const std::string& key, const DeprecatedAlias& alias) {
  asked_.insert(key);
  if (!Has(alias.old_key)) return key;
  if (Has(key)) {
    Fail(alias.old_key, fmt::format("give '{}' or its deprecated spelling '{}', not both", key,
                                    alias.old_key));
  }
  deprecated_.insert(alias.old_key);
  std::cerr << "softmpc: warning: " << file_ << ": '" << Path(alias.old_key)
            << "' is deprecated, write '" << key << "'\n";
  return alias.old_key;
}

void StrictReader::RequireKey(const std::string& key) {
  asked_.insert(key);
  if (!Has(key) || Get(key).IsNull()) Fail(key, "missing required key");
}

namespace {
template <typename T>
T As(const StrictReader& r, const YAML::Node& n, const std::string& path, const char* what) {
  if (!n.IsScalar()) throw ConfigError(r.file(), path, TypeRefusal(what, ""));
  T v;
  if (!YAML::convert<T>::decode(n, v)) {
    throw ConfigError(r.file(), path, TypeRefusal(what, "'" + n.Scalar() + "'"));
  }
  return v;
}
}  // namespace

double StrictReader::Number(const YAML::Node& node, const std::string& path) const {
  const double v = As<double>(*this, node, path, "a number");
  if (!std::isfinite(v)) {
    throw ConfigError(file_, path, TypeRefusal("a finite number", "'" + node.Scalar() + "'"));
  }
  return v;
}

Eigen::Vector3d StrictReader::Vector3(const YAML::Node& node, const std::string& path) const {
  if (!node.IsSequence()) throw ConfigError(file_, path, Vector3Message(""));
  if (node.size() != 3) {
    throw ConfigError(file_, path, Vector3Message(fmt::format("{} entries", node.size())));
  }
  Eigen::Vector3d v;
  for (std::size_t i = 0; i < 3; ++i) v[static_cast<int>(i)] = Number(node[i], IndexKey(path, i));
  return v;
}

void StrictReader::Read(const std::string& key, double* out) {
  if (!Take(key)) return;
  *out = Number(Get(key), Path(key));
}

void StrictReader::Read(const std::string& key, double* out, const Bounds& bounds) {
  if (!Take(key)) return;
  const double v = Number(Get(key), Path(key));
  if (!bounds.Contains(v)) Fail(key, bounds.Refusal(v));
  *out = v;
}

void StrictReader::Read(const std::string& key, std::optional<double>* out) {
  if (!Take(key) || Get(key).IsNull()) return;
  *out = Number(Get(key), Path(key));
}

void StrictReader::Read(const std::string& key, int* out) {
  if (!Take(key)) return;
  *out = As<int>(*this, Get(key), Path(key), "an integer");
}

void StrictReader::Read(const std::string& key, int* out, int lo, int hi) {
  if (!Take(key)) return;
  const int v = As<int>(*this, Get(key), Path(key), "an integer");
  if (v < lo || v > hi) Fail(key, IntegerRefusal(v, lo, hi));
  *out = v;
}

void StrictReader::Read(const std::string& key, long* out) {
  if (!Take(key)) return;
  *out = As<long>(*this, Get(key), Path(key), "an integer");
}

void StrictReader::Read(const std::string& key, std::uint64_t* out) {
  if (!Take(key)) return;
  *out = As<std::uint64_t>(*this, Get(key), Path(key), "a non-negative integer");
}

void StrictReader::Read(const std::string& key, bool* out) {
  if (!Take(key)) return;
  *out = As<bool>(*this, Get(key), Path(key), "true or false");
}

void StrictReader::Read(const std::string& key, std::string* out) {
  if (!Take(key)) return;
  *out = As<std::string>(*this, Get(key), Path(key), "a string");
}

void StrictReader::ReadChoice(const std::string& key, const std::vector<std::string>& allowed,
                              std::string* out) {
  if (!Take(key)) return;
  const std::string v = As<std::string>(*this, Get(key), Path(key), "a string");
  for (const auto& a : allowed) {
    if (a == v) {
      *out = v;
      return;
    }
  }
  Fail(key, UnknownValueMessage(v, allowed));
}

void StrictReader::Read(const std::string& key, Eigen::VectorXd* out, int size, bool allow_scalar) {
  if (!Take(key)) return;
  const YAML::Node n = Get(key);
  if (n.IsScalar() && allow_scalar && size >= 0) {
    const double v = As<double>(*this, n, Path(key), "a number or a list of numbers");
    if (!std::isfinite(v)) Fail(key, "expected finite numbers");
    out->setConstant(size, v);
    return;
  }
  if (!n.IsSequence()) Fail(key, "expected a list of numbers");
  if (size >= 0 && static_cast<int>(n.size()) != size) {
    Fail(key, fmt::format("expected a list of {} numbers, got {}", size, n.size()));
  }
  out->resize(static_cast<int>(n.size()));
  for (std::size_t i = 0; i < n.size(); ++i) {
    const double v = As<double>(*this, n[i], Path(key), "a list of numbers");
    if (!std::isfinite(v)) Fail(key, "expected finite numbers");
    (*out)[static_cast<int>(i)] = v;
  }
}

void StrictReader::Read(const std::string& key, Eigen::VectorXd* out, int size, bool allow_scalar,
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

void StrictReader::Read(const std::string& key, Eigen::Vector3d* out) {
  if (!Take(key)) return;
  *out = Vector3(Get(key), Path(key));
}

void StrictReader::Read(const std::string& key, std::vector<Eigen::Vector3d>* out,
                        const std::string& what) {
  const std::size_t n = ListSize(key, "a list of " + what);
  if (!Has(key)) return;
  out->clear();
  const YAML::Node list = Get(key);
  for (std::size_t i = 0; i < n; ++i) out->push_back(Vector3(list[i], IndexKey(Path(key), i)));
}

StrictReader StrictReader::Child(const std::string& key) {
  Take(key);
  return StrictReader(Has(key) ? Get(key) : YAML::Node(), file_, Path(key));
}

std::size_t StrictReader::ListSize(const std::string& key, const std::string& what) {
  if (!Take(key)) return 0;
  const YAML::Node n = Get(key);
  if (n.IsNull()) return 0;
  if (!n.IsSequence()) Fail(key, "expected " + what);
  return n.size();
}

StrictReader StrictReader::Entry(const std::string& key, std::size_t i) {
  const YAML::Node list = Get(key);
  return StrictReader(list[i], file_, IndexKey(Path(key), i));
}

YAML::Node StrictReader::Raw(const std::string& key) {
  if (!Take(key)) return YAML::Node();
  return Get(key);
}

void StrictReader::Finish() const {
  if (!node_ || !node_.IsMap()) return;
  for (const auto& kv : node_) {
    const std::string key = kv.first.as<std::string>();
    if (!used_.count(key) && !asked_.count(key) && !deprecated_.count(key)) {
      std::set<std::string> allowed;
      for (const auto& a : asked_)
        if (!deprecated_.count(a)) allowed.insert(a);
      Fail(key, UnknownKeyMessage(key, allowed));
    }
  }
}

void StrictReader::Invalid(const std::string& why) const {
  std::string key, rest;
  if (SplitInvalid(why, &key, &rest) && asked_.count(key)) Fail(key, rest);
  FailHere(why);
}

}  // namespace softmpc
