// Options of the arm pictures (reports/arm_pictures.h), apart so the report's options hold them.
#pragma once

#include <string>

namespace softmpc {

enum class ArmView { k3d, kXz, kXy };
/// "3d", "xz", "xy" → view; throws std::invalid_argument naming the choices otherwise.
ArmView ParseArmView(const std::string& name);
const char* ArmViewName(ArmView view);

struct ArmPictureOptions {
  ArmView view = ArmView::k3d;
  std::string gnuplot = "gnuplot";
  int max_frames = 120;         ///< GIF frames at most (log rows taken at an even stride)
  int strip_instants = 4;       ///< panels of the still strip (evenly over the run, end included)
  int points_per_section = 24;  ///< backbone samples per PCC section
  int gif_size_px = 640;
  int panel_width_px = 360, panel_height_px = 420;
  int strip_key_px = 70, strip_title_px = 30;  ///< strip room for the key (bottom), title (top)
  double range_margin = 0.08;   ///< axis ranges: the drawn extent plus this fraction on each side
  int outline_points = 48;      ///< points per obstacle outline circle
  double mount_half_width_m = 0.03;  ///< the base mount drawn at z = 0
  bool render = true;           ///< false: write the data and scripts only, do not run gnuplot
  std::string arm_file;         ///< "" : the run's (meta.json scenario.arm)
};

}  // namespace softmpc
