"""Opening dmpcsim's SQLite files read-only, and saving figures."""
import pathlib
import sqlite3


def readonly_uri(path):
    """The read-only URI of a file: its path percent-encoded (a '#' or '%' in a file name
    is part of the name, not of the URI's syntax)."""
    return pathlib.Path(path).resolve().as_uri() + "?mode=ro"


def open_readonly(path, required, what):
    """A read-only connection to `path`, which must hold the tables/views `required`."""
    db = sqlite3.connect(readonly_uri(path), uri=True)
    try:
        names = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type IN ('table', 'view')")}
        if not set(required) <= names:
            raise ValueError(f"{path}: not {what}")
    except BaseException:
        db.close()
        raise
    return db


def save_figure(fig, outdir, name):
    """Writes outdir/name.png and outdir/name.svg; returns their paths."""
    paths = []
    for ext in ("png", "svg"):
        p = outdir / f"{name}.{ext}"
        fig.savefig(p, dpi=110 if ext == "png" else None, bbox_inches="tight")
        paths.append(p)
    return paths
