"""Mean, sample sd and 95% confidence intervals, as app/src/stats.cpp computes them.

Student t for general metrics, Wilson score for 0/1 metrics (rates). The sweep plots pool
runs over the axes they do not show, so they compute these themselves; for a pooled group
that is one combination the result equals results.sqlite's aggregates (tested).
"""
import math

Z975 = 1.959963984540054
BINARY = {"collided", "converged"}


def _beta_cf(a, b, x):
    tiny, eps = 1e-300, 1e-16
    c, d = 1.0, 1.0 - (a + b) * x / (a + 1.0)
    d = 1.0 / (d if abs(d) >= tiny else tiny)
    h = d
    for m in range(1, 1001):
        m2 = 2.0 * m
        aa = m * (b - m) * x / ((a + m2 - 1) * (a + m2))
        d = 1 + aa * d
        d = tiny if abs(d) < tiny else d
        c = 1 + aa / c
        c = tiny if abs(c) < tiny else c
        d = 1 / d
        h *= d * c
        aa = -(a + m) * (a + b + m) * x / ((a + m2) * (a + m2 + 1))
        d = 1 + aa * d
        d = tiny if abs(d) < tiny else d
        c = 1 + aa / c
        c = tiny if abs(c) < tiny else c
        d = 1 / d
        delta = d * c
        h *= delta
        if abs(delta - 1) < eps:
            break
    return h


def _incomplete_beta(a, b, x):
    if x <= 0:
        return 0.0
    if x >= 1:
        return 1.0
    lbeta = math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b)
    front = math.exp(lbeta + a * math.log(x) + b * math.log1p(-x))
    if x < (a + 1) / (a + b + 2):
        return front * _beta_cf(a, b, x) / a
    return 1 - front * _beta_cf(b, a, 1 - x) / b


def _t_cdf(t, dof):
    tail = 0.5 * _incomplete_beta(dof / 2, 0.5, dof / (dof + t * t))
    return 1 - tail if t >= 0 else tail


def t_quantile(p, dof):
    """The p-quantile of Student's t with dof degrees of freedom."""
    if not (0 < p < 1) or dof < 1:
        raise ValueError("p in (0, 1), dof >= 1")
    if p == 0.5:
        return 0.0
    if p < 0.5:
        return -t_quantile(1 - p, dof)
    lo, hi = 0.0, 1.0
    while _t_cdf(hi, dof) < p:
        hi *= 2
    for _ in range(200):
        if hi - lo <= 1e-15 * hi:
            break
        mid = 0.5 * (lo + hi)
        if _t_cdf(mid, dof) < p:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def aggregate(values, binary):
    """(n, mean, sd, ci_low, ci_high) over the non-None values, in order."""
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
    half = t_quantile(0.975, n - 1) * sd / math.sqrt(n)
    return n, mean, sd, mean - half, mean + half
