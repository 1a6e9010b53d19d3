// The arm: parameters, structure and the constant matrices K, D, A.
//
// Units are SI everywhere (m, kg, s, rad, Pa). Curvature coordinates per PCC section are
// (θx, θy) = (θ cos φ, θ sin φ); q stacks them section after section, base to tip:
//
//   q[2i]   θx of section i      q[2i+1]   θy of section i
//
// Sections are numbered along the arm; segment s owns sections
// [first_section(s), first_section(s) + sections(s)). Pseudo-pressures u stack two entries
// per segment (u[2s], u[2s+1]) = C_s p_s, chamber pressures p stack three per segment.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

// ConfigError and LoadYamlFile live in common/; included here for the code that found them here.
#include "common/config_error.h"
#include "common/config_file.h"

namespace KDL {
class Chain;
}
namespace YAML {
class Node;
}

namespace softmpc {

class ArmData;

/// Physical bounds ValidateArmParams enforces (SI): beyond them a file is a typo, not an arm.
struct ArmBounds {
  static constexpr int kMaxSegments = 20;
  static constexpr int kMaxSectionsPerSegment = 50;  ///< work grows with the sections
  static constexpr double kMaxLength_m = 5;           ///< segment or connector
  static constexpr double kMaxMass_kg = 100;
  static constexpr double kMaxDiameter_m = 1;
  static constexpr double kMaxStiffness_Nm_per_rad = 1e4;
  static constexpr double kMaxDamping_Nms_per_rad = 1e4;
  static constexpr double kMaxActuationGain_Nm_per_Pa = 1e-2;
  static constexpr double kMaxPressure_Pa = 1e7;  ///< 100 bar
  static constexpr double kMaxGravity_mps2 = 100;
  static constexpr double kMaxValveTime_s = 10;  ///< tau_s and dead_time_s
};

/// One segment (one actuated unit with three chambers), split into `sections` PCC sections.
struct SegmentParams {
  double length_m = 0;                   ///< arc length L of the soft part
  int sections = 1;                      ///< PCC sections it is split into (≥ 1)
  double mass_kg = 0;                    ///< soft part mass, split equally over its sections
  double diameter_base_m = 0;            ///< outer diameter at its base
  double diameter_top_m = 0;             ///< outer diameter at its top
  double stiffness_nm_per_rad = 0;       ///< k_s, bending stiffness of the whole segment
  double damping_nms_per_rad = 0;        ///< d_s, bending damping of the whole segment
  double actuation_gain_nm_per_pa = 0;   ///< a_s, pseudo-pressure → generalised moment
  double connector_length_m = 0;         ///< rigid connector after the segment (may be 0)
  double connector_mass_kg = 0;          ///< its mass, at its midpoint (may be 0)
  /// C_s: rows θx, θy; column j is the bending direction of chamber j. Default
  /// [[1, −½, −½], [0, √3/2, −√3/2]] (chambers at 0°, 120°, 240°).
  Eigen::Matrix<double, 2, 3> chamber_directions;
};

/// Valve / tube dynamics of one chamber: first-order lag plus dead time.
struct ValveParams {
  double tau_s = 0;
  double dead_time_s = 0;
};

struct ArmParams {
  std::string name;
  double gravity_mps2 = 0;
  double p_max_pa = 0;                 ///< chamber pressure limit; chambers work in [0, p_max]
  std::vector<SegmentParams> segments;
  std::vector<ValveParams> valves;     ///< one per chamber (3 per segment)
};

/// Default chamber direction matrix C of docs/design.md.
Eigen::Matrix<double, 2, 3> DefaultChamberDirections();

/// Reads an arm YAML file (schema in config/arms/sopra.yaml). Throws ConfigError on a missing
/// key, a wrong type, a non-positive length/mass/stiffness/pressure limit or an unknown key.
ArmParams LoadArmParams(const std::filesystem::path& file);
/// Writes params as an arm YAML file that LoadArmParams reads back exactly.
void SaveArmParams(const ArmParams& params, const std::filesystem::path& file);
/// Checks ranges; throws ConfigError naming `source` and the key.
void ValidateArmParams(const ArmParams& params, const std::string& source);

/// Immutable model: structure, parameters, K, D, A and the KDL linkage (docs/design.md
/// "Conventions": immutable model, mutable data). Cheap to copy (the linkage is shared).
class ArmModel {
 public:
  static ArmModel FromYaml(const std::filesystem::path& file);
  static ArmModel FromParams(const ArmParams& params, const std::string& source = "<params>");

  /// A workspace with every buffer sized for this model; one per thread.
  ArmData MakeData() const;

  const ArmParams& params() const { return params_; }
  int num_segments() const { return static_cast<int>(params_.segments.size()); }
  int num_sections() const { return num_sections_; }
  int nq() const { return 2 * num_sections_; }
  int nu() const { return 2 * num_segments(); }          ///< pseudo-pressures
  int num_chambers() const { return 3 * num_segments(); }
  int nxi() const { return 8 * num_sections_; }          ///< linkage joints (8 per section)
  double p_max() const { return params_.p_max_pa; }
  double gravity() const { return params_.gravity_mps2; }

  int segment_of_section(int section) const { return section_segment_[section]; }
  int first_section(int segment) const { return segment_first_section_[segment]; }
  double section_length(int section) const { return section_length_[section]; }
  double section_mass(int section) const { return section_mass_[section]; }
  double section_radius(int section) const { return section_radius_[section]; }

  /// K (nq×nq): section i of segment s gets S·k_s·I₂ (S = sections of s).
  const Eigen::MatrixXd& K() const { return K_; }
  /// D (nq×nq): section i of segment s gets S·d_s·I₂.
  const Eigen::MatrixXd& D() const { return D_; }
  /// A (nq×nu): generalised force of the pseudo-pressures; each section of segment s gets a_s·I₂
  /// on u_s, so that A·(C p) is the force of chamber pressures p.
  const Eigen::MatrixXd& A() const { return A_; }
  /// A_p (nq×num_chambers) = A·blockdiag(C_s): generalised force of chamber pressures.
  const Eigen::MatrixXd& A_chambers() const { return A_chambers_; }

  /// The augmented rigid linkage (8 joints per section: RotX, RotY, RotZ of the first half
  /// rotation, two prismatic half-chords along −z with the section's body between them, then
  /// RotX, RotY, RotZ of the second half rotation; connectors are fixed segments).
  const KDL::Chain& chain() const { return *chain_; }
  const std::shared_ptr<const KDL::Chain>& shared_chain() const { return chain_; }

 private:
  ArmModel() = default;
  ArmParams params_;
  int num_sections_ = 0;
  std::vector<int> section_segment_, segment_first_section_;
  std::vector<double> section_length_, section_mass_, section_radius_;
  Eigen::MatrixXd K_, D_, A_, A_chambers_;
  std::shared_ptr<const KDL::Chain> chain_;
};

}  // namespace softmpc
