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


def damaged_copy(src, dst, statements):
    """damage(src, dst, statements); returns dst."""
    damage(src, dst, statements)
    return dst


def damage(src, dst, statements):
    """A copy of `src` with `statements` run on it, as someone editing it by hand could:
    the NOT NULL constraints of its tables are lifted first (through
    writable_schema) and CHECK constraints ignored, so that NULLs and out-of-range values can be put anywhere.
    Statements that SQLite still refuses (text in an INTEGER PRIMARY KEY) raise. Returns
    the number of rows the statements changed."""
    s = sqlite3.connect(f"file:{src}?mode=ro", uri=True)
    d = sqlite3.connect(dst)
    try:
        s.backup(d)
        d.execute("PRAGMA writable_schema = ON")
        d.execute("UPDATE sqlite_master SET sql = replace(sql, 'NOT NULL', '') "
                  "WHERE type = 'table' AND name NOT LIKE 'sqlite_%'")
        d.commit()
    finally:
        d.close()
        s.close()
    d = sqlite3.connect(dst)
    try:
        d.execute("PRAGMA ignore_check_constraints = ON")
        for sql in statements:
            d.execute(sql)
        d.commit()
        changes = d.total_changes
    finally:
        d.close()
    return changes
