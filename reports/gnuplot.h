// gnuplot as a subprocess, shared by the report's plots and the arm pictures.
#pragma once

#include <filesystem>
#include <string>

namespace softmpc {

/// Runs `exe script` in `dir` (gnuplot resolves relative paths against its working directory),
/// stdout discarded, stderr to dir/<script>.log. False with why (the exit status and the log's
/// last line) if it cannot be started or exits non-zero.
bool RunGnuplot(const std::string& exe, const std::filesystem::path& dir,
                const std::filesystem::path& script, std::string* why);

/// s as a gnuplot single-quoted string.
std::string GnuplotQuote(const std::string& s);

/// The colour of the i-th controller of a figure (cycles after the palette's end), as
/// "#rrggbb"; every plot of a figure gives controller i this colour.
std::string ControllerColour(int i);

}  // namespace softmpc
