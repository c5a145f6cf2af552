"""Saving figures. (Opening dmpcsim's files is logfile.py's: every reader goes through its
validated, read-only open.)"""


def save_figure(fig, outdir, name):
    """Writes outdir/name.png and outdir/name.svg; returns their paths."""
    paths = []
    for ext in ("png", "svg"):
        p = outdir / f"{name}.{ext}"
        fig.savefig(p, dpi=110 if ext == "png" else None, bbox_inches="tight")
        paths.append(p)
    return paths
