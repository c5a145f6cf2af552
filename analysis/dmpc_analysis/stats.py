"""The sweep's aggregates as study/sweep/src/stats.cpp computed them (docs/SWEEPS.md).

No statistic of the sweep is computed here: it writes, in results.sqlite's `pooled` table, the
aggregates (n, mean, sd, 95% interval, its method) of the runs grouped by no, one, two or
all of its dimensions, and the plots read those. The intervals are a seeded percentile
bootstrap for continuous metrics and Wilson for 0/1 metrics, computed in one place
(C++), so that the report and results.csv agree to the bit.

The one exception is run_ratio: a ratio of two metrics per run (the stale share), which the
sweep does not aggregate; the report averages it over the runs and shows their range.
"""
import math

BINARY = {"collided", "converged"}


def grouping_name(dims):
    """The `pooled.grouping` of a set of dimension names, in the sweep's axis order."""
    return ",".join(dims)


def pooled(db, metric_column, grouping, key_axes, label):
    """{tuple of labels of key_axes (label(value) of each): (n, mean, sd, lo, hi, runs, distinct)}
    of results.sqlite's pooled rows for the metric whose column name is metric_column,
    grouped by `grouping` (grouping_name). Missing values are NaN."""
    nan = float("nan")
    cols = "".join(f'p."{a}", ' for a in key_axes)
    out = {}
    for row in db.execute(
            f"SELECT {cols}p.n, p.mean, p.sd, p.ci95_low, p.ci95_high, p.runs, p.distinct_runs "
            "FROM pooled p JOIN metrics m ON m.name = p.metric WHERE m.column_name = ? AND p.grouping = ?",
            (metric_column, grouping)):
        k = len(key_axes)
        key = tuple(label(v) for v in row[:k])
        n, mean, sd, lo, hi, runs, distinct = row[k:]
        out[key] = (n, nan if mean is None else mean, nan if sd is None else sd,
                    nan if lo is None else lo, nan if hi is None else hi, runs, distinct)
    return out


def run_ratio(db, numerator, denominator, key_axes, label):
    """{tuple of labels of key_axes: (n, mean, sd, min, max, runs, distinct)} of the ratio
    numerator / denominator of two metric columns, taken per ok run of the runs table (a
    run whose denominator is 0 or NULL, or whose numerator is NULL, has no value), grouped by
    the key_axes columns (the first axis of each dimension kept) like a pooled row: the mean
    of the runs' ratios (clamped into their range, as the sweep clamps its means), the sample
    sd, and in place of an interval the range of the ratios, min to max. `runs` counts the
    group's runs present, `distinct` the distinct fingerprints of its ok runs.

    This is the one figure the report computes itself: the sweep aggregates each metric, not
    a ratio of two (the mean of the per-run ratios is not the ratio of the mean counts), and
    its intervals are the C++ bootstrap's, which this does not imitate: so no interval."""
    nan = float("nan")
    k = len(key_axes)
    cols = "".join(f'"{a}", ' for a in key_axes)
    groups = {}
    for row in db.execute(f'SELECT {cols}status, "{numerator}", "{denominator}", fingerprint FROM runs ORDER BY run'):
        key = tuple(label(v) for v in row[:k])
        status, num, den, fingerprint = row[k:]
        g = groups.setdefault(key, {"values": [], "runs": 0, "fingerprints": set()})
        g["runs"] += 1
        if status != "ok":
            continue
        g["fingerprints"].add(fingerprint)
        # (a value that is not a number, in results from elsewhere, is no value)
        if isinstance(num, (int, float)) and isinstance(den, (int, float)) and den > 0:
            v = num / den
            if math.isfinite(v):
                g["values"].append(v)
    out = {}
    for key, g in groups.items():
        vals = g["values"]
        n = len(vals)
        if n:
            lo, hi = min(vals), max(vals)
            mean = min(max(math.fsum(vals) / n, lo), hi)
            sd = math.sqrt(math.fsum((v - mean) ** 2 for v in vals) / (n - 1)) if n > 1 else 0.0
        else:
            mean = sd = lo = hi = nan
        out[key] = (n, mean, sd, lo, hi, g["runs"], len(g["fingerprints"]))
    return out


def axes(db):
    """The sweep's axes: [(name, field, [labels in order], zip group, unit)] (loaders.Sweep.axes;
    sweep_plots.axes)."""
    out = []
    for pos, name, field, z, unit in db.execute("SELECT position, name, field, zip, unit FROM axes ORDER BY position").fetchall():
        labels = [r[0] for r in db.execute("SELECT label FROM axis_values WHERE axis = ? ORDER BY position", (pos,))]
        out.append((name, field, labels, z or "", unit or ""))
    return out
