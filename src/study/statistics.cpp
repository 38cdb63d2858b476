#include "ntk_sac/study/statistics.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>
#include <stdexcept>

#include "ntk_sac/support/files.h"

namespace ntk_sac::study {

Interval bootstrap_mean(const std::vector<double>& values, double level, int resamples,
                        std::uint64_t seed) {
  if (values.empty()) throw std::invalid_argument("bootstrap_mean: no values");
  if (!(level > 0 && level < 1) || resamples < 1)
    throw std::invalid_argument("bootstrap_mean: level in (0, 1) and resamples >= 1");
  Interval out;
  out.n = values.size();
  double sum = 0;
  for (double v : values) sum += v;
  out.estimate = sum / double(values.size());
  if (values.size() == 1) {
    out.low = out.high = out.estimate;
    return out;
  }
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<std::size_t> pick(0, values.size() - 1);
  std::vector<double> means(static_cast<std::size_t>(resamples));
  for (double& m : means) {
    double s = 0;
    for (std::size_t i = 0; i < values.size(); ++i) s += values[pick(rng)];
    m = s / double(values.size());
  }
  std::sort(means.begin(), means.end());
  const double tail = (1 - level) / 2;
  auto quantile = [&](double q) {  // linear interpolation between order statistics
    const double at = q * double(means.size() - 1);
    const auto i = std::size_t(std::floor(at));
    const std::size_t j = std::min(i + 1, means.size() - 1);
    return means[i] + (at - double(i)) * (means[j] - means[i]);
  };
  out.low = quantile(tail);
  out.high = quantile(1 - tail);
  return out;
}

Curve read_eval_csv(const std::string& path) {
  std::istringstream in(support::read_regular_file(path));
  std::string line;
  if (!std::getline(in, line) || line.rfind("step,mean_return", 0) != 0)
    throw std::runtime_error(path + ": not an eval.csv (no step,mean_return header)");
  Curve c;
  for (int n = 2; std::getline(in, line); ++n) {
    if (line.empty()) continue;
    std::istringstream row(line);
    std::int64_t step = 0;
    double mean = 0;
    char comma = 0;
    if (!(row >> step >> comma >> mean) || comma != ',' || !std::isfinite(mean))
      throw std::runtime_error(path + " line " + std::to_string(n) + ": bad row '" + line + "'");
    if (!c.steps.empty() && step < c.steps.back())
      throw std::runtime_error(path + " line " + std::to_string(n) + ": steps go backwards");
    c.steps.push_back(step);
    c.returns.push_back(mean);
  }
  return c;
}

double area_under_curve(const Curve& curve) {
  if (curve.steps.empty()) throw std::invalid_argument("area_under_curve: empty curve");
  if (curve.steps.size() == 1 || curve.steps.back() == curve.steps.front())
    return curve.returns.front();
  double area = 0;
  for (std::size_t i = 1; i < curve.steps.size(); ++i)
    area += 0.5 * (curve.returns[i] + curve.returns[i - 1]) *
            double(curve.steps[i] - curve.steps[i - 1]);
  return area / double(curve.steps.back() - curve.steps.front());
}

std::optional<std::int64_t> steps_to_threshold(const Curve& curve, double threshold) {
  for (std::size_t i = 0; i < curve.steps.size(); ++i)
    if (curve.returns[i] >= threshold) return curve.steps[i];
  return std::nullopt;
}

}  // namespace ntk_sac::study
