// dm_control's rewards.tolerance(): 1 inside [lower, upper], a sigmoid of the distance outside.
#pragma once

#include <string>

namespace ntk_sac::tasks {

enum class Sigmoid {
  kGaussian,
  kHyperbolic,
  kLongTail,
  kReciprocal,
  kCosine,
  kLinear,
  kQuadratic,
  kTanhSquared
};

/// Parses "gaussian", "long_tail", ... (dm_control's names); throws std::invalid_argument.
Sigmoid sigmoid_from_name(const std::string& name);
const char* sigmoid_name(Sigmoid sigmoid);

/// s(d) of dm_control's rewards._sigmoids(): the sigmoid scaled so that s(1) = value_at_margin.
/// d >= 0 is the distance from the bounds in units of the margin.
double sigmoid_value(double d, double value_at_margin, Sigmoid sigmoid);

/// 1 if lower <= x <= upper; else 0 if margin == 0; else sigmoid((distance to bounds) / margin).
/// `upper` may be +infinity and `lower` -infinity. Throws std::invalid_argument if lower > upper,
/// margin < 0, or value_at_margin is outside (0, 1) ([0, 1) for cosine, linear, quadratic).
double tolerance(double x, double lower, double upper, double margin = 0,
                 Sigmoid sigmoid = Sigmoid::kGaussian, double value_at_margin = 0.1);

}  // namespace ntk_sac::tasks
