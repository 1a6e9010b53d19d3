// Small helpers of the options' IsValid(std::string* why) convention: a failed check writes its
// message ("KEY must ...") to *why and returns false.
#pragma once

#include <cmath>
#include <string>

namespace softmpc {

inline bool Fail(std::string* why, const std::string& text) {
  if (why) *why = text;
  return false;
}

inline bool FinitePositive(double v) { return std::isfinite(v) && v > 0; }
inline bool FiniteNonNegative(double v) { return std::isfinite(v) && v >= 0; }

}  // namespace softmpc
