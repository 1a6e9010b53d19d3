// Options of the plants, the sensor model and the state estimator.
//
// Every struct has in-class defaults that mirror the shipped YAML files (config/plants/*.yaml,
// where users set them) and an IsValid(why). Loaders read a YAML file or node; an unknown key,
// a wrong type or an invalid value throws ConfigError(file, key, why).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "model/obstacle.h"

namespace YAML {
class Node;
}

namespace softmpc {

/// Motion-capture and pressure-sensor model. Noise is zero-mean Gaussian, drawn from a
/// std::mt19937_64 seeded from (seed, sample index), so a run is reproducible and a restored
/// plant draws the same noise as the original.
struct SensorOptions {
  /// Samples per second; 0 means a fresh sample at every Measure() after a Step().
  double rate_hz = 0;
  double position_noise_m = 0;  ///< σ of each position component of every frame
  double rotation_noise_rad =
      0;  ///< σ of each component of a rotation vector applied to every frame
  double pressure_noise_pa = 0;  ///< σ of every measured chamber pressure
  std::uint64_t seed = 1;
  bool IsValid(std::string* why) const;
};

/// Parameter mismatch between the plant and the controller's model: the plant's arm is
/// `arm_file` if given (else the controller's arm), with its stiffnesses, dampings, masses
/// (segment and connector) and actuation gains multiplied by the scale factors.
struct MismatchOptions {
  std::string arm_file;
  double stiffness_scale = 1;
  double damping_scale = 1;
  double mass_scale = 1;
  double actuation_scale = 1;
  bool IsValid(std::string* why) const;
};

/// Overrides of the arm's valve dynamics (ArmParams.valves) for every chamber; unset keeps
/// the arm's values. `scale` multiplies each chamber's lag and dead time (after the overrides):
/// a plant whose valves are uniformly slower (> 1) or faster (< 1) than the arm file's.
struct ValveOptions {
  std::optional<double> tau_s;
  std::optional<double> dead_time_s;
  double scale = 1;
  bool IsValid(std::string* why) const;
};

/// CvodePlant (config/plants/cvode.yaml).
struct CvodePlantOptions {
  double rtol = 1e-8;       ///< CVODE relative tolerance
  double atol = 1e-10;      ///< CVODE absolute tolerance on q (rad) and q̇ (rad/s)
  double atol_pa = 1e-4;    ///< CVODE absolute tolerance on the chamber pressures (Pa)
  long max_steps = 200000;  ///< CVODE internal steps per integration piece
  double max_step_s = 0;    ///< CVODE maximum internal step; 0 = unlimited
  MismatchOptions mismatch;
  ValveOptions valves;
  SensorOptions sensor;
  bool IsValid(std::string* why) const;
};

/// BulletPlant (config/plants/bullet.yaml).
struct BulletPlantOptions {
  int links_per_segment = 8;  ///< bending joints (and rigid links) per segment
  double substep_s =
      1e-4;  ///< fixed internal step; a Step(dt) takes ceil(dt/substep) equal substeps
  double twist_stiffness_ratio = 10;  ///< twist spring of a joint / its bending spring
  double twist_damping_ratio = 1;     ///< twist damper of a joint / its bending damper
  /// The joint dampers are integrated implicitly with the mass matrix of the chain, refreshed
  /// every this many substeps (the dampers of short links are far too stiff for an explicit step).
  int damping_update_substeps = 10;
  int solver_iterations = 50;        ///< Bullet constraint solver iterations (contacts)
  double obstacle_margin_m = 0.001;  ///< collision margin of boxes, cylinders and plates
  std::vector<Obstacle> obstacles;
  MismatchOptions mismatch;
  ValveOptions valves;
  SensorOptions sensor;
  bool IsValid(std::string* why) const;
};

/// The twin's unexplained motion (plants/twin_plant.h): a coloured generalised force per curvature
/// coordinate (common/coloured_noise.h), seeded from the sensor seed.
struct TwinDisturbanceOptions {
  bool enabled = false;
  Eigen::VectorXd std_nm;              ///< stationary σ per coordinate (N m)
  Eigen::VectorXd correlation_time_s;  ///< per coordinate (s)
  double step_s = 0.01;                ///< grid the force is held on (s)
  bool IsValid(std::string* why) const;
};

/// The twin's valves, per chamber: a lead c (1 + k e^(−t/τo)) times a gain, clamped to
/// [0, saturation], then a dead time and a first-order lag (plants/twin_plant.h).
struct TwinValveResponseOptions {
  bool enabled = false;
  Eigen::VectorXd tau_s, dead_time_s, overshoot, overshoot_time_s, gain, saturation_pa;
  bool IsValid(std::string* why) const;
};

/// The twin's curvature measurement: latency, white noise per coordinate, dropouts (the last
/// measurement held) starting as a Poisson process with exponential durations.
struct TwinMeasurementOptions {
  bool enabled = false;
  Eigen::VectorXd q_noise_rad;  ///< σ per coordinate (rad)
  double latency_s = 0;
  double dropout_rate_hz = 0;
  double dropout_mean_s = 0;
  /// The motion-capture tip's offset from the kinematics of the measured q, as the lab's logs
  /// show it (identification/twin_fit.h, FitTipOffset): the measured tip frame's position moves
  /// by g(q) + e, g a quadratic in the measured q (coefficients per axis on QuadraticFeatures,
  /// model/residual_model.h: 1, q_i, q_i q_j for i ≤ j), e coloured noise per axis (common/coloured_noise.h, on the
  /// disturbance's grid). Only the position moves: the estimator reads a one-section segment's
  /// curvature from the frames' rotations. Off with the measurement off.
  struct TipOffset {
    bool enabled = false;
    Eigen::VectorXd x_m, y_m, z_m;       ///< coefficients of g's axes (m)
    Eigen::VectorXd std_m;               ///< e's stationary σ per axis (3, m)
    Eigen::VectorXd correlation_time_s;  ///< e's correlation time per axis (3, s)
  } tip_offset;
  /// false: the tip frame is the end of the last segment, its connector left out, as the lab's
  /// code computed the logged tip (the frames of the other segment ends are unchanged); applies
  /// with the rest of the measurement off too (then to the true q).
  bool tip_connector = true;
  /// true: the tip frame's position is where motion capture's markers put it, the kinematics of
  /// the delayed true q, not of the noisy measured q (the logged tip is motion capture's, not the
  /// kinematics of the logged q: data/sopra/README.md); its rotation and the other frames stay the
  /// measured q's (the estimator reads the rotations, the metrics the tip). The tip offset, when
  /// on, adds to it.
  bool tip_from_markers = false;
  /// > 0: each measurement also carries the motion-capture frame this long before it
  /// (Measurement::previous_frames, its own noise draw, held with it in a dropout), from which an
  /// estimator with `velocity: frames` differentiates q as the lab's curvature calculator did
  /// (the last two frames of its 100 Hz loop). 0: no previous frame. Applies with the rest of
  /// the measurement off too (then the true q's frame, without noise).
  double velocity_interval_s = 0;
  bool IsValid(std::string* why) const;
};

/// The twin's learned residual: the systematic part of the motion the identified model does not
/// explain, a generalised force r(q, q̇, C p) (model/residual_model.h, fitted by `softmpc identify
/// --fit residual` on the fit logs) evaluated at the plant's state on the disturbance's grid and
/// held over each grid piece, added to the disturbance.
struct TwinResidualOptions {
  bool enabled = false;
  std::string file;  ///< the residual file (relative to the options file that names it)
  bool IsValid(std::string* why) const;
};

/// The twin's damping: the plant's bending damping on every segment times `scale`. The
/// identified damping comes from the logs' short-horizon prediction of q, in which the motion
/// capture's noise at the arm's 1.7 Hz mode hides how little the arm damps it; the scale is
/// fitted in closed loop instead, on replays of the fit logs (the figure twin_damping, docs/twin.md),
/// to the 2 Hz swing of their real error.
struct TwinDampingOptions {
  bool enabled = false;
  double scale = 1;
  bool IsValid(std::string* why) const;
};

/// The arm as it differs from run to run: each segment's bending stiffness times e^(σ_s z_s),
/// z_s standard normal, drawn once per plant from its seed (a run's arm; the same for a restored
/// plant).
struct TwinArmVariationOptions {
  bool enabled = false;
  Eigen::VectorXd stiffness_log_std;  ///< σ_s per segment
  bool IsValid(std::string* why) const;
};

/// The keys of a plant's options that name files, as (section, key): resolved relative to the
/// options file that names them (LoadPlantOptionsYaml, and a scenario's twin options).
inline constexpr std::pair<const char*, const char*> kPlantFileKeys[] = {
    {"mismatch", "arm_file"}, {"residual", "file"}};

/// TwinPlant (config/plants/twin.yaml): the cvode plant's keys and the five parts.
struct TwinPlantOptions {
  CvodePlantOptions cvode;
  TwinDampingOptions damping;
  TwinArmVariationOptions arm_variation;
  TwinDisturbanceOptions disturbance;
  TwinResidualOptions residual;
  TwinValveResponseOptions valve_response;
  TwinMeasurementOptions measurement;
  bool IsValid(std::string* why) const;
};

/// StateEstimator (config/plants/estimator.yaml).
struct EstimatorOptions {
  /// Cutoff of the first-order filter on the finite-difference q̇ (Hz).
  double derivative_cutoff_hz = 20;
  /// How q̇ is made: `steps`, the filtered difference of consecutive measurements; `frames`, the
  /// unfiltered difference of each measurement's frames and its previous_frames (a sensor that
  /// carries them: the twin with measurement.velocity_interval_s), as the lab's code did.
  enum class Velocity { kSteps, kFrames } velocity = Velocity::kSteps;
  bool IsValid(std::string* why) const;
};

// ---- YAML (schema: config/plants/*.yaml). `source` names the file in errors. ----
/// The `mismatch` section of a plant's options (as in config/plants/*.yaml).
MismatchOptions MismatchOptionsFromYaml(const YAML::Node& node, const std::string& source);
SensorOptions SensorOptionsFromYaml(const YAML::Node& node, const std::string& source,
                                    const std::string& key = "sensor");
CvodePlantOptions CvodePlantOptionsFromYaml(const YAML::Node& node, const std::string& source);
BulletPlantOptions BulletPlantOptionsFromYaml(const YAML::Node& node, const std::string& source);
TwinPlantOptions TwinPlantOptionsFromYaml(const YAML::Node& node, const std::string& source);
EstimatorOptions EstimatorOptionsFromYaml(const YAML::Node& node, const std::string& source);

/// A plant's options file as YAML, a relative mismatch.arm_file resolved against the file's
/// directory when it does not exist relative to the working directory.
YAML::Node LoadPlantOptionsYaml(const std::filesystem::path& file);
/// The same, from a file (arm_file resolved as by LoadPlantOptionsYaml).
CvodePlantOptions LoadCvodePlantOptions(const std::filesystem::path& file);
BulletPlantOptions LoadBulletPlantOptions(const std::filesystem::path& file);
EstimatorOptions LoadEstimatorOptions(const std::filesystem::path& file);

}  // namespace softmpc
