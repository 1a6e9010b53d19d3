// Arm parameter files: LoadArmParams (on the core's StrictReader), ValidateArmParams (the ranges
// and ArmBounds) and SaveArmParams. The model built from the parameters is in arm_model.cc;
// ConfigError, LoadYamlFile and the reader are in common/.
#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "common/config_file.h"
#include "common/strict_reader.h"
#include "model/arm_model.h"

namespace softmpc {

namespace {

// A valve quantity: one number for every chamber, or a list with one per chamber.
std::vector<double> ReadPerChamber(StrictReader& valves, const std::string& key, int num_chambers) {
  valves.RequireKey(key);
  const std::string path = valves.Path(key);
  const YAML::Node n = valves.Raw(key);
  std::vector<double> out;
  if (n.IsSequence()) {
    if (static_cast<int>(n.size()) != num_chambers) {
      throw ConfigError(valves.file(), path,
                        "expected one value per chamber (" + std::to_string(num_chambers) +
                            "), got " + std::to_string(n.size()));
    }
    for (std::size_t i = 0; i < n.size(); ++i) out.push_back(valves.Number(n[i], IndexKey(path, i)));
  } else {
    out.assign(num_chambers, valves.Number(n, path));
  }
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (!(out[i] >= 0)) throw ConfigError(valves.file(), path, "must be >= 0");
  }
  return out;
}

Eigen::Matrix<double, 2, 3> ReadDirections(const StrictReader& r, const YAML::Node& n,
                                           const std::string& path) {
  if (!n.IsSequence() || n.size() != 2) {
    throw ConfigError(r.file(), path, "expected a 2x3 matrix [[..3..], [..3..]]");
  }
  Eigen::Matrix<double, 2, 3> C;
  for (int i = 0; i < 2; ++i) {
    if (!n[i].IsSequence() || n[i].size() != 3) {
      throw ConfigError(r.file(), path, "expected a 2x3 matrix [[..3..], [..3..]]");
    }
    for (int j = 0; j < 3; ++j) {
      C(i, j) = r.Number(n[i][j], IndexKey(IndexKey(path, i), j));
    }
  }
  return C;
}

}  // namespace

ArmParams LoadArmParams(const std::filesystem::path& file) {
  const std::string f = file.string();
  const YAML::Node root = LoadYamlFile(file);
  if (!root.IsMap()) throw ConfigError(f, "", "expected a mapping");
  StrictReader r(root, f);
  r.Allow({"name", "gravity_mps2", "p_max_pa", "valves", "segments", "safe_pressures_pa"},
          {"p_max_Pa"});
  ArmParams p;
  r.Require("name", &p.name);
  r.Require("gravity_mps2", &p.gravity_mps2, NonNegative());
  r.Require("p_max_pa", DeprecatedAlias{"p_max_Pa"}, &p.p_max_pa, Positive());
  r.RequireKey("segments");
  const std::size_t num_segments = r.ListSize("segments", "a non-empty list of segments");
  if (num_segments == 0) r.Fail("segments", "expected a non-empty list of segments");
  constexpr int kAnyCount = std::numeric_limits<int>::max();
  for (std::size_t i = 0; i < num_segments; ++i) {
    StrictReader s = r.Entry("segments", i);
    s.Allow({"length_m", "sections", "mass_kg", "diameter_base_m", "diameter_top_m",
             "stiffness_nm_per_rad", "damping_nms_per_rad", "actuation_gain_nm_per_pa", "connector",
             "chamber_directions"},
            {"stiffness_Nm_per_rad", "damping_Nms_per_rad", "actuation_gain_Nm_per_Pa"});
    SegmentParams sp;
    s.Require("length_m", &sp.length_m, Positive());
    s.Require("sections", &sp.sections, 1, kAnyCount);
    s.Require("mass_kg", &sp.mass_kg, Positive());
    s.Require("diameter_base_m", &sp.diameter_base_m, Positive());
    s.Require("diameter_top_m", &sp.diameter_top_m, Positive());
    s.Require("stiffness_nm_per_rad", DeprecatedAlias{"stiffness_Nm_per_rad"}, &sp.stiffness_nm_per_rad, Positive());
    s.Require("damping_nms_per_rad", DeprecatedAlias{"damping_Nms_per_rad"}, &sp.damping_nms_per_rad, NonNegative());
    s.Require("actuation_gain_nm_per_pa", DeprecatedAlias{"actuation_gain_Nm_per_Pa"}, &sp.actuation_gain_nm_per_pa, Positive());
    s.RequireKey("connector");
    StrictReader c = s.Child("connector");
    c.Allow({"length_m", "mass_kg"});
    c.Require("length_m", &sp.connector_length_m, NonNegative());
    c.Require("mass_kg", &sp.connector_mass_kg, NonNegative());
    sp.chamber_directions =
        s.Has("chamber_directions")
            ? ReadDirections(s, s.Raw("chamber_directions"), s.Path("chamber_directions"))
            : DefaultChamberDirections();
    p.segments.push_back(sp);
  }
  r.RequireKey("valves");
  StrictReader valves = r.Child("valves");
  valves.Allow({"tau_s", "dead_time_s"});
  const int nc = 3 * static_cast<int>(p.segments.size());
  auto tau = ReadPerChamber(valves, "tau_s", nc);
  auto dead = ReadPerChamber(valves, "dead_time_s", nc);
  for (int i = 0; i < nc; ++i) p.valves.push_back({tau[i], dead[i]});
  // Optional: what the valve driver applies when commands stop (softmpc plant-server's
  // watchdog, realtime/plant_server.h reads it); one value or one per chamber, in [0, p_max].
  // Checked here, not part of ArmParams (SaveArmParams does not write it).
  if (r.Has("safe_pressures_pa")) {
    const std::vector<double> safe = ReadPerChamber(r, "safe_pressures_pa", nc);
    for (std::size_t i = 0; i < safe.size(); ++i)
      if (!(safe[i] <= p.p_max_pa))
        r.Fail("safe_pressures_pa", "must be in [0, p_max_pa] (0 … " + FormatNumber(p.p_max_pa) +
                                        " Pa), got " + FormatNumber(safe[i]));
  }
  ValidateArmParams(p, f);
  return p;
}

void ValidateArmParams(const ArmParams& p, const std::string& source) {
  auto bad = [&](const std::string& key, const std::string& why) {
    throw ConfigError(source, key, why);
  };
  using B = ArmBounds;
  auto at_most = [&](double v, double max, const std::string& key, const char* unit) {
    if (v > max)
      bad(key, "implausible: " + FormatNumber(v) + " " + unit + " (at most " + FormatNumber(max) + ")");
  };
  if (!(p.gravity_mps2 >= 0) || !std::isfinite(p.gravity_mps2)) bad("gravity_mps2", "must be >= 0");
  at_most(p.gravity_mps2, B::kMaxGravity_mps2, "gravity_mps2", "m/s^2");
  if (!(p.p_max_pa > 0) || !std::isfinite(p.p_max_pa)) bad("p_max_pa", "must be > 0");
  at_most(p.p_max_pa, B::kMaxPressure_Pa, "p_max_pa", "Pa");
  if (p.segments.empty()) bad("segments", "expected at least one segment");
  if (p.segments.size() > static_cast<std::size_t>(B::kMaxSegments))
    bad("segments", "at most " + std::to_string(B::kMaxSegments) + " segments");
  for (std::size_t i = 0; i < p.segments.size(); ++i) {
    const auto& s = p.segments[i];
    const std::string path = "segments[" + std::to_string(i) + "].";
    auto pos = [&](double v, const char* key) {
      if (!(v > 0) || !std::isfinite(v)) bad(path + key, "must be > 0");
    };
    auto nonneg = [&](double v, const char* key) {
      if (!(v >= 0) || !std::isfinite(v)) bad(path + key, "must be >= 0");
    };
    pos(s.length_m, "length_m");
    at_most(s.length_m, B::kMaxLength_m, path + "length_m", "m");
    if (s.sections < 1) bad(path + "sections", "must be >= 1");
    if (s.sections > B::kMaxSectionsPerSegment)
      bad(path + "sections", "at most " + std::to_string(B::kMaxSectionsPerSegment) +
                                 " sections per segment, got " + std::to_string(s.sections));
    pos(s.mass_kg, "mass_kg");
    at_most(s.mass_kg, B::kMaxMass_kg, path + "mass_kg", "kg");
    pos(s.diameter_base_m, "diameter_base_m");
    at_most(s.diameter_base_m, B::kMaxDiameter_m, path + "diameter_base_m", "m");
    pos(s.diameter_top_m, "diameter_top_m");
    at_most(s.diameter_top_m, B::kMaxDiameter_m, path + "diameter_top_m", "m");
    pos(s.stiffness_nm_per_rad, "stiffness_nm_per_rad");
    at_most(s.stiffness_nm_per_rad, B::kMaxStiffness_Nm_per_rad, path + "stiffness_nm_per_rad",
            "Nm/rad");
    nonneg(s.damping_nms_per_rad, "damping_nms_per_rad");
    at_most(s.damping_nms_per_rad, B::kMaxDamping_Nms_per_rad, path + "damping_nms_per_rad",
            "Nms/rad");
    pos(s.actuation_gain_nm_per_pa, "actuation_gain_nm_per_pa");
    at_most(s.actuation_gain_nm_per_pa, B::kMaxActuationGain_Nm_per_Pa,
            path + "actuation_gain_nm_per_pa", "Nm/Pa");
    nonneg(s.connector_length_m, "connector.length_m");
    at_most(s.connector_length_m, B::kMaxLength_m, path + "connector.length_m", "m");
    nonneg(s.connector_mass_kg, "connector.mass_kg");
    at_most(s.connector_mass_kg, B::kMaxMass_kg, path + "connector.mass_kg", "kg");
    if (!s.chamber_directions.allFinite()) bad(path + "chamber_directions", "must be finite");
    // The three chamber directions must span the plane with a positive null vector, so that a
    // common pressure offset exists that does not bend (C n = 0, n > 0).
    const Eigen::Vector3d r0 = s.chamber_directions.row(0).transpose();
    const Eigen::Vector3d r1 = s.chamber_directions.row(1).transpose();
    Eigen::Vector3d n = r0.cross(r1);
    if (n.norm() < 1e-9) bad(path + "chamber_directions", "rows must be linearly independent");
    if (n.sum() < 0) n = -n;
    if ((n.array() <= 0).any()) {
      bad(path + "chamber_directions",
          "every chamber must be able to balance the others: the null vector of C must be positive");
    }
  }
  if (p.valves.size() != 3 * p.segments.size()) {
    bad("valves", "expected one entry per chamber (" + std::to_string(3 * p.segments.size()) + ")");
  }
  for (std::size_t i = 0; i < p.valves.size(); ++i) {
    const auto& v = p.valves[i];
    if (!(v.tau_s >= 0) || !(v.dead_time_s >= 0) || !std::isfinite(v.tau_s) ||
        !std::isfinite(v.dead_time_s)) {
      bad("valves", "tau_s and dead_time_s must be finite and >= 0");
    }
    at_most(v.tau_s, B::kMaxValveTime_s, "valves.tau_s[" + std::to_string(i) + "]", "s");
    at_most(v.dead_time_s, B::kMaxValveTime_s, "valves.dead_time_s[" + std::to_string(i) + "]",
            "s");
  }
}

void SaveArmParams(const ArmParams& p, const std::filesystem::path& file) {
  YAML::Emitter out;
  out.SetDoublePrecision(17);
  out << YAML::BeginMap;
  out << YAML::Key << "name" << YAML::Value << p.name;
  out << YAML::Key << "gravity_mps2" << YAML::Value << p.gravity_mps2;
  out << YAML::Key << "p_max_pa" << YAML::Value << p.p_max_pa;
  out << YAML::Key << "valves" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "tau_s" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (const auto& v : p.valves) out << v.tau_s;
  out << YAML::EndSeq;
  out << YAML::Key << "dead_time_s" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (const auto& v : p.valves) out << v.dead_time_s;
  out << YAML::EndSeq << YAML::EndMap;
  out << YAML::Key << "segments" << YAML::Value << YAML::BeginSeq;
  for (const auto& s : p.segments) {
    out << YAML::BeginMap;
    out << YAML::Key << "length_m" << YAML::Value << s.length_m;
    out << YAML::Key << "sections" << YAML::Value << s.sections;
    out << YAML::Key << "mass_kg" << YAML::Value << s.mass_kg;
    out << YAML::Key << "diameter_base_m" << YAML::Value << s.diameter_base_m;
    out << YAML::Key << "diameter_top_m" << YAML::Value << s.diameter_top_m;
    out << YAML::Key << "stiffness_nm_per_rad" << YAML::Value << s.stiffness_nm_per_rad;
    out << YAML::Key << "damping_nms_per_rad" << YAML::Value << s.damping_nms_per_rad;
    out << YAML::Key << "actuation_gain_nm_per_pa" << YAML::Value << s.actuation_gain_nm_per_pa;
    out << YAML::Key << "connector" << YAML::Value << YAML::Flow << YAML::BeginMap;
    out << YAML::Key << "length_m" << YAML::Value << s.connector_length_m;
    out << YAML::Key << "mass_kg" << YAML::Value << s.connector_mass_kg << YAML::EndMap;
    out << YAML::Key << "chamber_directions" << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (int i = 0; i < 2; ++i) {
      out << YAML::Flow << YAML::BeginSeq;
      for (int j = 0; j < 3; ++j) out << s.chamber_directions(i, j);
      out << YAML::EndSeq;
    }
    out << YAML::EndSeq << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
  const std::filesystem::path tmp = file.string() + ".tmp";
  {
    std::ofstream os(tmp);
    if (!os) throw std::runtime_error("cannot write " + tmp.string());
    os << "# arm parameters written by softmpc (SI units)\n" << out.c_str() << "\n";
    if (!os) throw std::runtime_error("cannot write " + tmp.string());
  }
  std::filesystem::rename(tmp, file);
}

}  // namespace softmpc
