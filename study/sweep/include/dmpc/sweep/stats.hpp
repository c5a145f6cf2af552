#pragma once
// Summary statistics for sweep aggregates: mean, sample standard deviation and a 95%
// confidence interval for the mean that never leaves the range of its metric
// (docs/SWEEPS.md, "Confidence intervals"):
//  - percentile bootstrap, for every metric but the 0/1 ones, for n >= 2: the 2.5% and
//    97.5% quantiles of the means of kBootstrapResamples resamples drawn with
//    replacement from a keyed random stream (seed, n), so the same values give the same
//    bits. Every resample mean lies within [min, max] of the values (clamped against
//    rounding), hence so does the interval, and so within any range the metric has;
//  - Wilson score, for 0/1 metrics (rates such as `collided`), which stays inside [0, 1]
//    and is not degenerate at a rate of 0 or 1.
// This is the one implementation: the sweep writes its aggregates, pooled ones included
// (results.sqlite's pooled table), and analysis/ reads them.
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace dmpc::study {

// The bootstrap's defaults: its seed and the number of resamples.
constexpr std::uint64_t kBootstrapSeed = 1;
constexpr std::size_t kBootstrapResamples = 4000;

struct Aggregate {
  std::size_t n = 0;       // values (NULLs excluded)
  double mean = 0, sd = 0; // mean: within [min, max] (clamped against rounding); sd: sample standard deviation (n - 1), 0 if n < 2
  double ci_low = 0, ci_high = 0;  // NaN if n < 2 (bootstrap) or n == 0 (Wilson)
  std::string method;      // "bootstrap", "wilson" or "" (no values)
};

// Aggregates the values in order (the order fixes the floating-point sums).
// `binary`: use the Wilson interval (every value must be 0 or 1); otherwise the
// percentile bootstrap with `seed` and `resamples` (>= 1).
Aggregate aggregate(const std::vector<double>& values, bool binary, std::uint64_t seed = kBootstrapSeed,
                    std::size_t resamples = kBootstrapResamples);

// The percentile bootstrap interval alone: {low, high} at levels (1 -/+ 0.95) / 2 (type 7
// quantiles of the sorted resample means), NaN if values.size() < 2.
std::pair<double, double> bootstrap_interval(const std::vector<double>& values, std::uint64_t seed,
                                             std::size_t resamples);

}  // namespace dmpc::study
