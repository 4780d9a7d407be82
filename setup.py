"""Build step that ships the top-level ``tasks/`` and ``controllers/`` folders inside the package.

The metadata is in setup.cfg. Setuptools' package data can only name files inside a package, and these
folders stay at the repository's top level (users read and copy them there), so the build copies them into
``toolmacgyver/_data/`` of the built package; :func:`toolmacgyver._data.data_dir` finds them there.
"""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent
SHIPPED = {
    "tasks": ("*.toml", "*.md", "*.stl", "*.obj", "*.ply", "*.off", "*.glb", "*.gltf"),
    "controllers": ("*.json", "*.md"),
}  # the files of each folder that are shipped


class BuildPyWithData(build_py):
    def run(self):
        super().run()
        for folder, patterns in SHIPPED.items():
            target = Path(self.build_lib) / "toolmacgyver" / "_data" / folder
            target.mkdir(parents=True, exist_ok=True)
            for pattern in patterns:
                for source in sorted((HERE / folder).glob(pattern)):
                    shutil.copy2(source, target / source.name)


setup(cmdclass={"build_py": BuildPyWithData})
