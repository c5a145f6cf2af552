"""pip install ./analysis (pyproject.toml holds the metadata). The one thing pyproject.toml
cannot say: the package reads eventlog/schema.sql, which lives beside analysis/ in the
tree, so the build copies it into the package (dmpc_analysis/schema.sql in the wheel;
logfile._schema_file reads it there)."""
import pathlib
import shutil

from setuptools import setup
from setuptools.command.build_py import build_py

SCHEMA = pathlib.Path(__file__).resolve().parent.parent / "eventlog" / "schema.sql"


class BuildWithSchema(build_py):
    def run(self):
        super().run()
        if not SCHEMA.is_file():
            raise SystemExit(f"{SCHEMA}: not found; build dmpc_analysis from the dmpcsim source tree (pip install ./analysis)")
        shutil.copyfile(SCHEMA, pathlib.Path(self.build_lib) / "dmpc_analysis" / "schema.sql")


setup(cmdclass={"build_py": BuildWithSchema})
