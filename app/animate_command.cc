// `softmpc animate RUN_DIR [--out F.gif] [--view 3d|xz|xy]`: the arm's backbone over the run as
// an animated GIF and a still PNG strip of a few instants (reports/arm_pictures.h).
#include <fmt/core.h>

#include <memory>

#include "app/cli_checks.h"
#include "app/command_registry.h"
#include "reports/arm_pictures.h"

namespace softmpc::app {
namespace {

struct AnimateArgs {
  std::string dir, out, view = "3d", arm, gnuplot = "gnuplot";
  ArmPictureOptions options;
  bool no_render = false;
};

CommandRegistrar registrar("animate", [](CLI::App& parent) {
  auto args = std::make_shared<AnimateArgs>();
  CLI::App* cmd = parent.add_subcommand(
      "animate", "The arm's backbone over a run: animated GIF and a still PNG strip");
  cmd->add_option("run_dir", args->dir,
                  "Run directory (meta.json, log.csv), or an output directory with one run")
      ->required();
  cmd->add_option("--out,-o", args->out,
                  "GIF to write (default RUN_DIR/arm_<view>.gif); the strip is <stem>_strip.png");
  cmd->add_option("--view", args->view, "3d, xz (side) or xy (from above)")
      ->check(CLI::IsMember({"3d", "xz", "xy"}));
  cmd->add_option("--arm", args->arm, "Arm file to draw with (default: the run's)");
  cmd->add_option("--frames", args->options.max_frames, "GIF frames at most")
      ->check(IntegerIn(1));
  cmd->add_option("--instants", args->options.strip_instants, "Panels of the still strip")
      ->check(IntegerIn(1));
  cmd->add_option("--gnuplot", args->gnuplot, "gnuplot executable");
  cmd->add_flag("--no-render", args->no_render,
                "Write gnuplot's data and script next to the GIF instead of the pictures (a "
                "rendering run keeps them in a temporary directory it removes)");
  return CommandHandle{cmd, [args]() {
                         ArmPictureOptions o = args->options;
                         o.view = ParseArmView(args->view);
                         o.arm_file = args->arm;
                         o.gnuplot = args->gnuplot;
                         o.render = !args->no_render;
                         const std::filesystem::path gif =
                             args->out.empty()
                                 ? std::filesystem::path(args->dir) /
                                       fmt::format("arm_{}.gif", args->view)
                                 : std::filesystem::path(args->out);
                         const ArmPictureResult r = AnimateRun(args->dir, gif, o);
                         if (!o.render) {
                           fmt::print("wrote {} (render with: cd {} && {} {})\n",
                                      r.script.string(), r.script.parent_path().string(),
                                      o.gnuplot, r.script.filename().string());
                           return 0;
                         }
                         if (!r.rendered) {
                           fmt::print(stderr, "softmpc: pictures not written: {}\n", r.problem);
                           return 1;
                         }
                         fmt::print("wrote {} and {}\n", r.gif.string(), r.strip.string());
                         return 0;
                       }};
});

}  // namespace
}  // namespace softmpc::app
