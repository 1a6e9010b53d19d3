// The strict configuration reader: the checks and messages every config file shares (bounds,
// unknown keys, choices, IsValid texts) and StrictReader, the one reader of YAML mappings
// (arm files, plant options, controller options). Every error is a ConfigError naming the file
// and the full dotted key path as the user wrote it (`valves.tau_s`,
// `segments[1].stiffness_nm_per_rad`, `solver.type`). The JSON front-end of scenarios and
// suites (common/json_reader.h, for documents merged and recorded as JSON) uses the same
// checks and messages; together they are the project's one configuration reader.
#pragma once

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "common/config_error.h"

namespace softmpc {

// ---- Checks and messages shared by every reader ----

/// Admissible values of a number: [lo, hi], an end open where `open_lo` / `open_hi`. Option
/// readers give every number physical bounds, so a typo (a horizon of 10000, a period of 1e9 s)
/// is refused at its key instead of failing later with a bare allocation or solver error.
/// An infinite `hi` is a sign check only ("> 0", ">= 0").
struct Bounds {
  double lo = 0, hi = 0;
  bool open_lo = false, open_hi = false;
  bool Contains(double v) const;
  std::string Describe() const;  ///< e.g. "in (0, 10]"; "> 0" when hi is infinite
  /// Why `v` is refused: "expected a number in (0, 10], got 20", or "must be > 0, got 0" when
  /// hi is infinite.
  std::string Refusal(double v) const;
};
/// (0, hi]; without hi any positive number.
inline Bounds Positive(double hi = std::numeric_limits<double>::infinity()) {
  return {0.0, hi, true, false};
}
/// [0, hi]; without hi any non-negative number.
inline Bounds NonNegative(double hi = std::numeric_limits<double>::infinity()) {
  return {0.0, hi, false, false};
}

/// Numbers in messages: "{:g}" (0.5, 1e+30).
std::string FormatNumber(double v);
/// "expected an integer in [lo, hi], got v"; "must be >= lo, got v" when hi is the int maximum.
std::string IntegerRefusal(long long v, long long lo, long long hi);
/// "a, b, c".
std::string JoinList(const std::vector<std::string>& items);
/// "unknown key (allowed: a, b, c)".
std::string UnknownKeyMessage(const std::set<std::string>& allowed);
/// The same for `key`, with a hint when it is an allowed key in another unit (keys carry their
/// SI unit: `tau_ms` for `tau_s`):
/// "unknown key (allowed: …); keys carry their unit: write 'tau_s' (s), not 'tau_ms' (ms)".
std::string UnknownKeyMessage(const std::string& key, const std::set<std::string>& allowed);
/// "unknown value 'x' (expected one of: a, b)".
std::string UnknownValueMessage(const std::string& value, const std::vector<std::string>& allowed);
/// A value of the wrong type: "expected WHAT", then ", got GOT" if `got` is not empty (both
/// faces of the reader: YAML quotes the scalar, JSON gives the value as JSON).
std::string TypeRefusal(const std::string& what, const std::string& got);
/// What a refusal of a non-3-vector says: "expected a list of 3 numbers [x, y, z]", then
/// ", got GOT" if `got` is not empty.
std::string Vector3Message(const std::string& got);

/// Splits an IsValid message of the form "KEY must ..." (the options' IsValid convention) into
/// KEY (a key path: letters, digits, '_', '.', '[', ']') and the rest ("must ..."). False, and
/// nothing set, when `why` does not start that way.
bool SplitInvalid(const std::string& why, std::string* key, std::string* rest);

/// Throws ConfigError for an IsValid message of the form "KEY must ..." at KEY; at the options
/// as a whole ("<options>") if it names none.
[[noreturn]] void ThrowInvalid(const std::string& source, const std::string& why);

/// An old spelling of a key, still read with a one-line deprecation warning on stderr.
struct DeprecatedAlias {
  std::string old_key;
};

// ---- The YAML reader ----

/// Reads one YAML mapping strictly. Optional reads keep the caller's default when the key is
/// absent; Require* reads refuse an absent key ("missing required key"). Every key read or
/// allowed is remembered: Finish() refuses the others, Allow() refuses them at once. Nested
/// mappings and list entries get readers of their own at their full key path.
class StrictReader {
 public:
  /// `node` may be null/undefined (then every optional read keeps its default); otherwise it
  /// must be a mapping. `path` is its key path in the file ("" at the root).
  StrictReader(const YAML::Node& node, std::string file, std::string path = "");

  const std::string& file() const { return file_; }
  const std::string& path() const { return path_; }
  /// The full key path of `key` in this mapping.
  std::string Path(const std::string& key) const { return JoinKey(path_, key); }
  bool Has(const std::string& key) const;
  [[noreturn]] void Fail(const std::string& key, const std::string& why) const;
  /// Fails at this mapping itself.
  [[noreturn]] void FailHere(const std::string& why) const;

  /// Refuses now any key of the mapping not in `keys` or `deprecated` (for files whose typos
  /// should be named before a missing key is). The message lists `keys` only: `deprecated` are
  /// old spellings still read (with their warning) by a Read or Require with DeprecatedAlias.
  void Allow(const std::set<std::string>& keys, const std::set<std::string>& deprecated = {});

  void Read(const std::string& key, double* out);
  /// A number that must lie inside `bounds`.
  void Read(const std::string& key, double* out, const Bounds& bounds);
  /// A number, or null / absent for none.
  void Read(const std::string& key, std::optional<double>* out);
  void Read(const std::string& key, int* out);
  void Read(const std::string& key, int* out, int lo, int hi);
  void Read(const std::string& key, long* out);
  void Read(const std::string& key, std::uint64_t* out);
  void Read(const std::string& key, bool* out);
  void Read(const std::string& key, std::string* out);
  /// A string that must be one of `allowed`.
  void ReadChoice(const std::string& key, const std::vector<std::string>& allowed,
                  std::string* out);
  /// A list of numbers; if `size` ≥ 0 its length must be `size`. A scalar is broadcast when
  /// `size` ≥ 0 and `allow_scalar`.
  void Read(const std::string& key, Eigen::VectorXd* out, int size = -1, bool allow_scalar = false);
  /// The same with every entry inside `bounds`.
  void Read(const std::string& key, Eigen::VectorXd* out, int size, bool allow_scalar,
            const Bounds& bounds);
  void Read(const std::string& key, Eigen::Vector3d* out);
  /// A list of [x, y, z] points; `what` says what it is in the message ("a list of WHAT").
  void Read(const std::string& key, std::vector<Eigen::Vector3d>* out, const std::string& what);

  /// Any Read, of `key` or of its deprecated spelling (read with a warning on stderr; both
  /// given is an error). Errors name the spelling the file used.
  template <typename T, typename... Rest>
  void Read(const std::string& key, const DeprecatedAlias& alias, T* out, Rest&&... rest) {
    Read(Spelling(key, alias), out, static_cast<Rest&&>(rest)...);
  }

  /// Refuses an absent (or null) key, else reads it as Read(key, ...) does.
  template <typename T, typename... Rest>
  void Require(const std::string& key, T* out, Rest&&... rest) {
    RequireKey(key);
    Read(key, out, static_cast<Rest&&>(rest)...);
  }
  /// Require, of `key` or of its deprecated spelling.
  template <typename T, typename... Rest>
  void Require(const std::string& key, const DeprecatedAlias& alias, T* out, Rest&&... rest) {
    Require(Spelling(key, alias), out, static_cast<Rest&&>(rest)...);
  }
  /// "missing required key" unless `key` is there (and not null).
  void RequireKey(const std::string& key);

  /// A nested mapping (absent: an empty reader); its keys are checked when its Finish() runs.
  StrictReader Child(const std::string& key);
  /// The number of entries of a list (absent or null: 0); anything but a list is refused with
  /// "expected " + `what`.
  std::size_t ListSize(const std::string& key, const std::string& what);
  /// A reader of entry `i` of the list `key` (a mapping), at path KEY[i].
  StrictReader Entry(const std::string& key, std::size_t i);
  /// The raw node of a key (marks it read); undefined if absent.
  YAML::Node Raw(const std::string& key);

  /// A finite number at `node`, refused at the full key path `path` (for values inside lists).
  double Number(const YAML::Node& node, const std::string& path) const;
  /// An [x, y, z] at `node`, refused at `path`.
  Eigen::Vector3d Vector3(const YAML::Node& node, const std::string& path) const;

  /// Refuses the first key that no Read/Require/Child/ListSize/Raw asked for and Allow did not
  /// allow ("unknown key (allowed: …)").
  void Finish() const;

  /// An IsValid message of these options: at KEY if it reads "KEY must ..." and KEY is a key
  /// this reader asked for, else at this mapping with the whole message.
  [[noreturn]] void Invalid(const std::string& why) const;

 private:
  bool Take(const std::string& key);
  YAML::Node Get(const std::string& key) const;
  std::string Spelling(const std::string& key, const DeprecatedAlias& alias);

  YAML::Node node_;
  std::string file_, path_;
  std::set<std::string> used_, asked_, deprecated_;
};

}  // namespace softmpc
