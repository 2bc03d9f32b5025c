"""Build hook (the project's metadata is in pyproject.toml).

- The import package is ``dde``; its source is the repository's ``pipeline/`` folder
  (the project's layout), mapped by ``package_dir``: every sub-package
  ``pipeline/<x>/`` is ``dde.<x>``.
- The thesis experiments, kept in the repository's top-level ``experiments/`` folder,
  ship inside the package as ``dde/_experiments/`` so that an installed dde runs them by
  name from any folder (``dde run thesis:fig-4.4-wheel2d-bump``;
  ``pipeline/spec/thesis.py`` finds them).
"""

from pathlib import Path

from setuptools import find_packages, setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent


class BuildWithExperiments(build_py):
    """``build_py`` plus a copy of experiments/**/*.yaml into dde/_experiments/."""

    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return  # an editable install reads experiments/ in the checkout itself
        source = HERE / "experiments"
        target = Path(self.build_lib) / "dde" / "_experiments"
        for spec in sorted(source.rglob("*.yaml")):
            dest = target / spec.relative_to(source)
            dest.parent.mkdir(parents=True, exist_ok=True)
            self.copy_file(str(spec), str(dest))


SOURCE = "pipeline"  # the folder of the import package dde
PACKAGES = ["dde", *(f"dde.{p}" for p in find_packages(SOURCE))]

setup(cmdclass={"build_py": BuildWithExperiments}, packages=PACKAGES,
      package_dir={"dde": SOURCE})
