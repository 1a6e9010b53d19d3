// gnuplot as a subprocess, shared by the report's plots and the arm pictures.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace softmpc {

/// Runs `exe script` in `dir` (gnuplot resolves relative paths against its working directory),
/// stdout discarded, stderr to dir/<script>.log. False with why (the exit status and the log's
/// last line) if it cannot be started or exits non-zero.
bool RunGnuplot(const std::string& exe, const std::filesystem::path& dir,
                const std::filesystem::path& script, std::string* why);

/// gnuplot scripts run up to `jobs` at a time, each as RunGnuplot runs one. Start() waits for a
/// free slot first; Finish() waits for every script started and is true if all succeeded, else
/// false with the first failure's reason (the others still ran). The destructor waits too.
class GnuplotPool {
 public:
  GnuplotPool(std::string exe, int jobs);
  GnuplotPool(const GnuplotPool&) = delete;
  GnuplotPool& operator=(const GnuplotPool&) = delete;
  ~GnuplotPool();
  void Start(const std::filesystem::path& dir, const std::filesystem::path& script);
  bool Finish(std::string* why);
  int started() const { return started_; }
  int finished() const { return finished_; }

 private:
  struct Job;
  void ReapOne();
  std::string exe_;
  int jobs_;
  std::vector<Job> running_;
  int started_ = 0, finished_ = 0;
  std::string problem_;
};

/// s as a gnuplot single-quoted string.
std::string GnuplotQuote(const std::string& s);

/// Multi-panel figures place their panels by hand (a layout's key would shrink the panel that
/// draws it): panel (row, col) of a rows × cols grid between the screen fractions `bottom` (room
/// for the key) and 1 − `top` (the title).
std::string GnuplotPanelAt(int rows, int cols, int row, int col, double bottom, double top);
/// The figure's one key as its own panel across the bottom (screen height `bottom`); entries are
/// plot specs of NaN curves in the panels' styles. Restores border, tics, grid, ranges, origin
/// and size afterwards.
std::string GnuplotKeyPanel(double bottom, const std::vector<std::string>& entries);

/// The colour of the i-th controller of a figure (cycles after the palette's end), as
/// "#rrggbb"; every plot of a figure gives controller i this colour.
std::string ControllerColour(int i);

}  // namespace softmpc
