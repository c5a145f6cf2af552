"""Copies of a log for the tests that need a changed one (another schema version, ...)."""
import sqlite3


def copy_with(src, dst, sql):
    """Copies the SQLite file `src` to `dst` (the backup API: a consistent copy of a log
    in any journal mode), then runs `sql` on the copy and commits."""
    s = sqlite3.connect(f"file:{src}?mode=ro", uri=True)
    d = sqlite3.connect(dst)
    try:
        s.backup(d)
        d.execute(sql)
        d.commit()
    finally:
        d.close()
        s.close()
    return dst
