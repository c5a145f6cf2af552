#pragma once
// Summary statistics for sweep aggregates: mean, sample standard deviation and a 95%
// confidence interval for the mean. Formulas (docs/SWEEPS.md):
//  - Student t: mean +- t(0.975, n-1) * sd / sqrt(n), for n >= 2;
//  - Wilson score, for 0/1 metrics (rates such as `collided`), which stays inside [0, 1]
//    and is not degenerate at a rate of 0 or 1.
// analysis/dmpc_analysis/stats.py repeats the arithmetic for pooled plots, with the t
// quantiles computed here (results.sqlite's t975 table), not a second implementation.
#include <cstddef>
#include <string>
#include <vector>

namespace dmpc::app {

// The p-quantile of Student's t distribution with `dof` degrees of freedom (dof >= 1),
// to about 1e-12 relative.
double student_t_quantile(double p, double dof);

struct Aggregate {
  std::size_t n = 0;       // values (NULLs excluded)
  double mean = 0, sd = 0; // sd: sample standard deviation (n - 1), 0 if n < 2
  double ci_low = 0, ci_high = 0;  // NaN if n < 2 (t) or n == 0 (Wilson)
  std::string method;      // "t", "wilson" or "" (no values)
};

// Aggregates the values in order (the order fixes the floating-point sums).
// `binary`: use the Wilson interval (every value must be 0 or 1).
Aggregate aggregate(const std::vector<double>& values, bool binary);

}  // namespace dmpc::app
