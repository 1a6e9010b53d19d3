// Pictures of the arm itself: its backbone (every PCC section as its arc, the connectors, the
// tip) at logged instants, with the reference and the obstacles, as an animated GIF and a still
// PNG strip of a few instants (gnuplot as a subprocess).
//
// The backbone comes from the run's own log (q0.. columns: the curvature the controller
// observed) through the model's frame functions (model/kinematics.h) on the arm file the run
// used (meta.json scenario.arm), so the picture is the controller's view of the arm; the
// measured tip (mocap, the log's tip columns) is drawn as its own marker next to the model's.
//
// Animation data (<stem>.dat; what the tests check): one gnuplot index block per frame, in
// time order; inside it one sub-block per part, base to tip, each preceded by a comment line
//   # section <i>      points along section i's arc, first at its base frame origin, last at
//                      its end frame origin (points_per_section of them, equal arc steps)
//   # connector <s>    segment s's connector: its two ends (only if its length is > 0)
// and the block starts with "# frame <k> row <r> time_s <t>". Columns: x_m y_m z_m (world).
// <stem>_marks.dat: per frame (index block) three lines: model tip, measured tip, reference.
// <stem>_tip.dat: the measured tip at every log row. <stem>_scene.dat: index 0 the reference
// path (every log row), index 1 the obstacles' outlines (spheres as circles in the view plane,
// three great circles in 3d), index 2 the base mount. The still strip has its own
// <stem>_strip.dat and <stem>_strip_marks.dat in the same layout. Lengths are metres.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "model/arm_data.h"
#include "model/arm_model.h"
#include "reports/arm_picture_options.h"
#include "reports/report.h"

namespace softmpc {

/// The backbone of the arm at one configuration, base to tip (world frame, m).
struct ArmBackbone {
  enum class Kind { kSection, kConnector };
  struct Part {
    Kind kind = Kind::kSection;
    int index = 0;  ///< section index (kSection) or segment index (kConnector)
    std::vector<Eigen::Vector3d> points;
  };
  std::vector<Part> parts;
  Eigen::Vector3d tip = Eigen::Vector3d::Zero();  ///< E(q), the model's tip
};

/// Fills `out` at q (nq): section i as `points_per_section` (≥ 2) points at equal arc steps
/// s·L_i, s = j/(n−1), each the end of the sub-arc of length s·L_i at the section's curvature
/// (SectionKinematics on (s·θx, s·θy)) placed in the section's base frame (Kinematics); then
/// each non-zero connector as its two ends. Runs Kinematics(model, data, q).
void SampleBackbone(const ArmModel& model, ArmData& data, const Eigen::Ref<const Eigen::VectorXd>& q,
                    int points_per_section, ArmBackbone* out);

struct ArmPictureResult {
  std::filesystem::path gif, strip, data, script;
  bool rendered = false;
  std::string problem;  ///< why gnuplot failed ("" if it ran, or render was false)
};

/// The arm model a run used: options.arm_file if given, else the run's scenario.arm. Throws
/// std::runtime_error naming the file if it is missing, and if the log's q columns do not match
/// the arm's sections.
ArmModel RunArm(const RunRecord& run, const std::string& arm_file = "");

/// `softmpc animate`: reads run_dir (a run directory with meta.json and log.csv, or an output
/// directory holding exactly one run under runs/) and writes gif and <gif stem>_strip.png, drawn
/// by gnuplot from data and a script in a temporary directory ($TMPDIR, else /tmp) that is
/// removed afterwards, so nothing else lands next to gif (result.data and .script are then
/// empty). With options.render false it writes only the data and the script, next to gif (then
/// `cd <gif's directory> && gnuplot <stem>.gp` draws the pictures). Throws std::runtime_error
/// naming what is missing or malformed.
ArmPictureResult AnimateRun(const std::filesystem::path& run_dir, const std::filesystem::path& gif,
                            const ArmPictureOptions& options);

/// The report's still strip: one row of panels per run (its controller's colour from
/// colours[i]), the same instants for every row. Data and script named after png. Returns false
/// with why if a run cannot be drawn (no arm, q columns mismatch) or gnuplot failed.
bool WriteArmStrip(const std::vector<const RunRecord*>& runs, const std::vector<std::string>& colours,
                   const std::filesystem::path& png, const ArmPictureOptions& options,
                   std::string* why);

}  // namespace softmpc
