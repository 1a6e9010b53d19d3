// Checks of command-line values that name the allowed range in words the user reads: CLI11's own
// (PositiveNumber, Range) print "Value 0 not in range 0.000000 to 1.79769e+308". CLI11 puts the
// option's name in front ("--jobs: must be an integer >= 1, got 0"); main() adds "softmpc: error: "
// and exits with status 2, like every other error on the command line. --help shows the range
// in place of the type (CommandLine's formatter: "--jobs INT >= 1").
#pragma once

#include <fmt/core.h>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <string>

namespace softmpc::app {

/// An integer in [lo, hi] (hi: no upper bound when it is the type's maximum).
inline CLI::Validator IntegerIn(long long lo,
                                long long hi = std::numeric_limits<long long>::max()) {
  const bool bounded = hi != std::numeric_limits<long long>::max();
  const std::string range = bounded ? fmt::format("an integer from {} to {}", lo, hi)
                                    : fmt::format("an integer >= {}", lo);
  return CLI::Validator(
      [lo, hi, range](std::string& text) -> std::string {
        errno = 0;
        char* end = nullptr;
        const long long v = std::strtoll(text.c_str(), &end, 10);
        if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE || v < lo ||
            v > hi)
          return fmt::format("must be {}, got '{}'", range, text);
        return "";
      },
      bounded ? fmt::format("INT {}..{}", lo, hi) : fmt::format("INT >= {}", lo));
}

/// A finite number in [lo, hi] (hi = +inf: no upper bound).
inline CLI::Validator NumberIn(double lo, double hi = std::numeric_limits<double>::infinity()) {
  const bool bounded = std::isfinite(hi);
  const std::string range = bounded ? fmt::format("a number from {} to {}", lo, hi)
                                    : fmt::format("a number >= {}", lo);
  return CLI::Validator(
      [lo, hi, range](std::string& text) -> std::string {
        errno = 0;
        char* end = nullptr;
        const double v = std::strtod(text.c_str(), &end);
        if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE ||
            !std::isfinite(v) || v < lo || v > hi)
          return fmt::format("must be {}, got '{}'", range, text);
        return "";
      },
      bounded ? fmt::format("NUMBER {}..{}", lo, hi) : fmt::format("NUMBER >= {}", lo));
}

}  // namespace softmpc::app
