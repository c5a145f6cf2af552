#include "dmpc/sweep/stats.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <tuple>

#include "dmpc/core/rng.hpp"

namespace dmpc::study {

std::pair<double, double> bootstrap_interval(const std::vector<double>& values, std::uint64_t seed,
                                             std::size_t resamples) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::size_t n = values.size();
  if (n < 2 || resamples == 0) return {nan, nan};
  const auto [lo_it, hi_it] = std::minmax_element(values.begin(), values.end());
  const double vmin = *lo_it, vmax = *hi_it;
  if (vmin == vmax) return {vmin, vmax};
  // Resample b draws its n indices from draws b * n .. b * n + n - 1 of the stream keyed by
  // n: the same (seed, n) gives the same resamples whatever else was aggregated before.
  RngStream rng(seed, stream_key("sweep.bootstrap", n));
  const auto dn = static_cast<double>(n);
  std::vector<double> means(resamples);
  for (std::size_t b = 0; b < resamples; ++b) {
    double sum = 0;
    for (std::size_t k = 0; k < n; ++k) {
      // An index in [0, n): floor(u * n) for u uniform on [0, 1) with 53 bits (bias
      // below n / 2^53; the min only guards n beyond 2^52).
      const auto idx = std::min(n - 1, static_cast<std::size_t>(rng.uniform01() * dn));
      sum += values[idx];
    }
    // A mean of values within [vmin, vmax] lies there; the clamp only undoes rounding.
    means[b] = std::clamp(sum / static_cast<double>(n), vmin, vmax);
  }
  std::sort(means.begin(), means.end());
  const auto quantile = [&](double p) {
    const double h = p * static_cast<double>(resamples - 1);
    const auto i = static_cast<std::size_t>(std::floor(h));
    if (i + 1 >= resamples) return means.back();
    const double a = means[i], c = means[i + 1];
    return std::clamp(a + (h - static_cast<double>(i)) * (c - a), a, c);
  };
  return {quantile(0.025), quantile(0.975)};
}

Aggregate aggregate(const std::vector<double>& values, bool binary, std::uint64_t seed, std::size_t resamples) {
  Aggregate a;
  a.n = values.size();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  a.ci_low = a.ci_high = nan;
  if (a.n == 0) return a;
  double sum = 0;
  for (double v : values) sum += v;
  // The mean of values lies within [min, max]; the clamp only undoes rounding (three
  // times 0.1 sum to 0.30000000000000004, whose third is not 0.1), so that the mean of
  // equal values is that value and lies within its interval.
  const auto [lo_it, hi_it] = std::minmax_element(values.begin(), values.end());
  a.mean = std::clamp(sum / static_cast<double>(a.n), *lo_it, *hi_it);
  if (a.n >= 2) {
    double ss = 0;
    for (double v : values) ss += (v - a.mean) * (v - a.mean);
    a.sd = std::sqrt(ss / static_cast<double>(a.n - 1));
  }
  const double n = static_cast<double>(a.n);
  if (binary) {
    constexpr double z = 1.959963984540054;  // the 0.975 quantile of the standard normal
    const double p = a.mean, z2n = z * z / n;
    const double centre = (p + z2n / 2) / (1 + z2n);
    const double half = z / (1 + z2n) * std::sqrt(p * (1 - p) / n + z2n / (4 * n));
    a.ci_low = std::max(0.0, centre - half);
    a.ci_high = std::min(1.0, centre + half);
    a.method = "wilson";
  } else {
    a.method = "bootstrap";
    std::tie(a.ci_low, a.ci_high) = bootstrap_interval(values, seed, resamples);
  }
  return a;
}

}  // namespace dmpc::study
