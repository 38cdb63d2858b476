// Statistics of a study's learning curves over seeds: the mean with a percentile bootstrap
// confidence interval, the area under a curve, the steps a curve takes to reach a return.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace ntk_sac::study {

/// An estimate with its confidence interval [low, high].
struct Interval {
  double estimate = 0, low = 0, high = 0;
  std::size_t n = 0;  ///< values it is computed from
};

/// The mean of `values` and its percentile bootstrap interval at `level` (resamples drawn with a
/// fixed seed: the same values give the same interval). One value: an interval of width 0.
Interval bootstrap_mean(const std::vector<double>& values, double level = 0.95,
                        int resamples = 10000, std::uint64_t seed = 1);

/// A learning curve: evaluation steps and mean returns (an eval.csv).
struct Curve {
  std::vector<std::int64_t> steps;
  std::vector<double> returns;
};

/// eval.csv's step and mean_return columns; throws std::runtime_error naming the file and line.
Curve read_eval_csv(const std::string& path);

/// The mean return over the steps the curve spans (trapezoids between evaluations, divided by
/// the span); a one-point curve's value.
double area_under_curve(const Curve& curve);

/// The first evaluation step whose return reaches `threshold`, if any.
std::optional<std::int64_t> steps_to_threshold(const Curve& curve, double threshold);

}  // namespace ntk_sac::study
