"""The sweep's aggregates as study/sweep/src/stats.cpp computed them (docs/SWEEPS.md).

Nothing is computed here: the sweep writes, in results.sqlite's `pooled` table, the
aggregates (n, mean, sd, 95% interval, its method) of the runs grouped by no, one, two or
all of its dimensions, and the plots read those. The intervals are a seeded percentile
bootstrap for continuous metrics and Wilson for 0/1 metrics, computed in one place
(C++), so that the report and results.csv agree to the bit.
"""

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
