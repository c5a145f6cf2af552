"""Mean, sample sd and 95% confidence intervals, as app/src/stats.cpp computes them.

Student t for general metrics, Wilson score for 0/1 metrics (rates). The sweep plots pool
runs over the axes they do not show, so they compute these themselves; for a pooled group
that is one combination the result equals results.sqlite's aggregates (tested). The
Student-t quantiles are not computed here: they are read from results.sqlite's t975
table, which the C++ side writes with the quantiles its own aggregates used
(docs/SWEEPS.md), so that one piece of code computes them.
"""
import math

Z975 = 1.959963984540054  # the 0.975 quantile of the standard normal
BINARY = {"collided", "converged"}


def t975(db):
    """The 0.975 quantile of Student's t by degrees of freedom, from results.sqlite's t975
    table (a function dof -> t). Beyond the table's last dof (10000) it is the normal
    quantile, within 1.3e-4 of the interval's width."""
    table = dict(db.execute("SELECT dof, t FROM t975"))
    top = max(table) if table else 0

    def quantile(dof):
        if dof < 1:
            raise ValueError("dof >= 1")
        if dof in table:
            return table[dof]
        if dof > top >= 10000:
            return Z975
        raise ValueError(f"results.sqlite has no t975 row for {dof} degrees of freedom")
    return quantile


def aggregate(values, binary, t_quantile):
    """(n, mean, sd, ci_low, ci_high) over the non-None values, in order; t_quantile:
    t975(db) of the sweep's results.sqlite."""
    v = [x for x in values if x is not None and not (isinstance(x, float) and math.isnan(x))]
    n = len(v)
    nan = float("nan")
    if n == 0:
        return 0, nan, nan, nan, nan
    mean = sum(v) / n
    sd = math.sqrt(sum((x - mean) * (x - mean) for x in v) / (n - 1)) if n >= 2 else 0.0
    if binary:
        z2n = Z975 * Z975 / n
        centre = (mean + z2n / 2) / (1 + z2n)
        half = Z975 / (1 + z2n) * math.sqrt(mean * (1 - mean) / n + z2n / (4 * n))
        return n, mean, sd, max(0.0, centre - half), min(1.0, centre + half)
    if n < 2:
        return n, mean, sd, nan, nan
    half = t_quantile(n - 1) * sd / math.sqrt(n)
    return n, mean, sd, mean - half, mean + half
