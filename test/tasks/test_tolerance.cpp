// tolerance() against dm_control's formulas (utils/rewards.py), recomputed here independently.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>

#include "ntk_sac/tasks/tolerance.h"

namespace ntk_sac::tasks {
namespace {

// s(d) written out again from the table, not calling the library.
double expected_sigmoid(Sigmoid s, double d, double v) {
  switch (s) {
    case Sigmoid::kGaussian: {
      double c = std::sqrt(-2 * std::log(v));
      return std::exp(-0.5 * (d * c) * (d * c));
    }
    case Sigmoid::kHyperbolic:
      return 1 / std::cosh(d * std::acosh(1 / v));
    case Sigmoid::kLongTail: {
      double c = std::sqrt(1 / v - 1);
      return 1 / ((d * c) * (d * c) + 1);
    }
    case Sigmoid::kReciprocal:
      return 1 / (std::abs(d) * (1 / v - 1) + 1);
    case Sigmoid::kCosine: {
      double c = std::acos(2 * v - 1) / M_PI;
      return std::abs(d * c) < 1 ? (1 + std::cos(M_PI * d * c)) / 2 : 0;
    }
    case Sigmoid::kLinear: {
      double c = 1 - v;
      return std::abs(d * c) < 1 ? 1 - d * c : 0;
    }
    case Sigmoid::kQuadratic: {
      double c = std::sqrt(1 - v);
      return std::abs(d * c) < 1 ? 1 - (d * c) * (d * c) : 0;
    }
    case Sigmoid::kTanhSquared: {
      double t = std::tanh(d * std::atanh(std::sqrt(1 - v)));
      return 1 - t * t;
    }
  }
  return -1;
}

const Sigmoid kAll[] = {Sigmoid::kGaussian,   Sigmoid::kHyperbolic, Sigmoid::kLongTail,
                        Sigmoid::kReciprocal, Sigmoid::kCosine,     Sigmoid::kLinear,
                        Sigmoid::kQuadratic,  Sigmoid::kTanhSquared};

class ToleranceTest : public testing::TestWithParam<Sigmoid> {};

TEST_P(ToleranceTest, OneInsideBoundsValueAtMarginAndFormulaBetween) {
  const Sigmoid s = GetParam();
  const double lower = -0.3, upper = 0.7, margin = 2.0;
  for (double v : {0.1, 0.4, 0.8}) {
    SCOPED_TRACE(std::string(sigmoid_name(s)) + " v=" + std::to_string(v));
    for (double x : {lower, 0.0, 0.2, upper})
      EXPECT_EQ(tolerance(x, lower, upper, margin, s, v), 1);
    // d = 1 on either side gives value_at_margin.
    EXPECT_NEAR(tolerance(upper + margin, lower, upper, margin, s, v), v, 1e-12);
    EXPECT_NEAR(tolerance(lower - margin, lower, upper, margin, s, v), v, 1e-12);
    // d = 0.5 and d = 1.7: the formula.
    for (double d : {0.5, 1.7}) {
      const double expected = expected_sigmoid(s, d, v);
      EXPECT_NEAR(tolerance(upper + d * margin, lower, upper, margin, s, v), expected, 1e-12);
      EXPECT_NEAR(tolerance(lower - d * margin, lower, upper, margin, s, v), expected, 1e-12);
    }
    // Strictly decreasing away from the bounds until it reaches 0 (finite-support sigmoids).
    EXPECT_GT(tolerance(upper + 0.5 * margin, lower, upper, margin, s, v),
              tolerance(upper + 0.9 * margin, lower, upper, margin, s, v));
  }
}

TEST_P(ToleranceTest, ZeroMarginIsAnIndicator) {
  const Sigmoid s = GetParam();
  EXPECT_EQ(tolerance(0.5, 0, 1, 0, s, 0.5), 1);
  EXPECT_EQ(tolerance(1.0001, 0, 1, 0, s, 0.5), 0);
  EXPECT_EQ(tolerance(-1e-9, 0, 1, 0, s, 0.5), 0);
}

TEST_P(ToleranceTest, NameRoundTrip) {
  EXPECT_EQ(sigmoid_from_name(sigmoid_name(GetParam())), GetParam());
}

INSTANTIATE_TEST_SUITE_P(AllSigmoids, ToleranceTest, testing::ValuesIn(kAll),
                         [](const testing::TestParamInfo<Sigmoid>& info) {
                           return std::string(sigmoid_name(info.param));
                         });

TEST(Tolerance, KnownValues) {
  // Points worked by hand: gaussian with v = 0.1 at d = 1 is 0.1; at d = 0.5 it is 0.1^(1/4).
  EXPECT_NEAR(tolerance(3, 0, 1, 2), 0.1, 1e-12);
  EXPECT_NEAR(tolerance(2, 0, 1, 2), std::pow(0.1, 0.25), 1e-12);
  // The cheetah / walker speed terms: linear with v = 0 is clip(x / target, 0, 1).
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_NEAR(tolerance(4, 10, inf, 10, Sigmoid::kLinear, 0), 0.4, 1e-12);
  EXPECT_EQ(tolerance(-1, 10, inf, 10, Sigmoid::kLinear, 0), 0);
  EXPECT_EQ(tolerance(12, 10, inf, 10, Sigmoid::kLinear, 0), 1);
  // Quadratic with v = 0 (cartpole's small_control): 1 - u^2.
  EXPECT_NEAR(tolerance(0.6, 0, 0, 1, Sigmoid::kQuadratic, 0), 1 - 0.36, 1e-12);
  EXPECT_EQ(tolerance(1.0, 0, 0, 1, Sigmoid::kQuadratic, 0), 0);
}

TEST(Tolerance, RejectsInvalidArguments) {
  EXPECT_THROW(tolerance(0, 1, 0), std::invalid_argument);      // lower > upper
  EXPECT_THROW(tolerance(0, 0, 1, -1), std::invalid_argument);  // margin < 0
  EXPECT_THROW(tolerance(2, 0, 1, 1, Sigmoid::kGaussian, 0), std::invalid_argument);
  EXPECT_THROW(tolerance(2, 0, 1, 1, Sigmoid::kTanhSquared, 1), std::invalid_argument);
  EXPECT_NO_THROW(tolerance(2, 0, 1, 1, Sigmoid::kCosine, 0));
  EXPECT_THROW(sigmoid_from_name("logistic"), std::invalid_argument);
}

}  // namespace
}  // namespace ntk_sac::tasks
