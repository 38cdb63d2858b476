// dm_control's rewards.tolerance(), written from its documented formulas
// (dm_control/utils/rewards.py).
#include "ntk_sac/tasks/tolerance.h"

#include <cmath>
#include <stdexcept>

namespace ntk_sac::tasks {

namespace {
struct NamedSigmoid {
  const char* name;
  Sigmoid sigmoid;
};
constexpr NamedSigmoid kSigmoids[] = {
    {"gaussian", Sigmoid::kGaussian},   {"hyperbolic", Sigmoid::kHyperbolic},
    {"long_tail", Sigmoid::kLongTail},  {"reciprocal", Sigmoid::kReciprocal},
    {"cosine", Sigmoid::kCosine},       {"linear", Sigmoid::kLinear},
    {"quadratic", Sigmoid::kQuadratic}, {"tanh_squared", Sigmoid::kTanhSquared},
};

// Sigmoids with finite support may reach 0 at the margin; the others only approach it.
bool allows_zero_at_margin(Sigmoid s) {
  return s == Sigmoid::kCosine || s == Sigmoid::kLinear || s == Sigmoid::kQuadratic;
}
}  // namespace

Sigmoid sigmoid_from_name(const std::string& name) {
  for (const auto& s : kSigmoids) {
    if (name == s.name) return s.sigmoid;
  }
  std::string valid;
  for (const auto& s : kSigmoids) valid += std::string(valid.empty() ? "" : ", ") + s.name;
  throw std::invalid_argument("unknown sigmoid '" + name + "' (valid: " + valid + ")");
}

const char* sigmoid_name(Sigmoid sigmoid) {
  for (const auto& s : kSigmoids) {
    if (s.sigmoid == sigmoid) return s.name;
  }
  return "?";
}

double sigmoid_value(double d, double v, Sigmoid sigmoid) {
  switch (sigmoid) {
    case Sigmoid::kGaussian: {
      const double x = d * std::sqrt(-2.0 * std::log(v));
      return std::exp(-0.5 * x * x);
    }
    case Sigmoid::kHyperbolic:
      return 1.0 / std::cosh(d * std::acosh(1.0 / v));
    case Sigmoid::kLongTail: {
      const double x = d * std::sqrt(1.0 / v - 1.0);
      return 1.0 / (x * x + 1.0);
    }
    case Sigmoid::kReciprocal:
      return 1.0 / (std::fabs(d) * (1.0 / v - 1.0) + 1.0);
    case Sigmoid::kCosine: {
      const double x = d * std::acos(2.0 * v - 1.0) / M_PI;
      return std::fabs(x) < 1.0 ? 0.5 * (1.0 + std::cos(M_PI * x)) : 0.0;
    }
    case Sigmoid::kLinear: {
      const double x = d * (1.0 - v);
      return std::fabs(x) < 1.0 ? 1.0 - x : 0.0;
    }
    case Sigmoid::kQuadratic: {
      const double x = d * std::sqrt(1.0 - v);
      return std::fabs(x) < 1.0 ? 1.0 - x * x : 0.0;
    }
    case Sigmoid::kTanhSquared: {
      const double t = std::tanh(d * std::atanh(std::sqrt(1.0 - v)));
      return 1.0 - t * t;
    }
  }
  return 0.0;
}

double tolerance(double x, double lower, double upper, double margin, Sigmoid sigmoid,
                 double value_at_margin) {
  if (!(lower <= upper)) throw std::invalid_argument("tolerance: lower bound > upper bound");
  if (!(margin >= 0)) throw std::invalid_argument("tolerance: margin must be >= 0");
  const double v = value_at_margin;
  const bool valid_v = allows_zero_at_margin(sigmoid) ? (v >= 0 && v < 1) : (v > 0 && v < 1);
  if (!valid_v) {
    throw std::invalid_argument(std::string("tolerance: value_at_margin out of range for ") +
                                sigmoid_name(sigmoid));
  }
  if (lower <= x && x <= upper) return 1.0;
  if (margin == 0) return 0.0;
  const double d = (x < lower ? lower - x : x - upper) / margin;
  return sigmoid_value(d, v, sigmoid);
}

}  // namespace ntk_sac::tasks
