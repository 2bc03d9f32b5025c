"""The Python API of many runs: ``dde.sweep(spec, axes=...)`` as ``dde sweep`` does."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from dde.run.api import SpecLike, _raw


def sweep(spec: SpecLike, overrides: Mapping[str, Any] | list[str] | None = None, *,
          axes: Mapping[str, list] | None = None, results: str | Path = "results",
          jobs: int | None = None, scheduler: str | None = None,
          dask_local: int | None = None, force: bool = False, progress: bool = False,
          shared_results: bool = False):
    """Run the sweep of a spec (its ``sweep:`` section, and/or ``axes``: dotted key →
    values) as ``dde sweep`` does; returns the
    :class:`~dde.batch.sweep.SweepResult` (``.table`` is the sweep table).
    ``scheduler``: a Dask scheduler's address (e.g. ``LocalCluster().scheduler_address``);
    its workers return the outputs unless ``shared_results``."""
    from dde.batch.sweep import plan_from_raw, run_sweep
    from dde.threads import blas_threads

    with blas_threads(1):
        # changed in the call (overrides, axes): its own <name>+<sweep key> folder
        plan = plan_from_raw(_raw(spec, overrides), dict(axes or {}) or None,
                             variant=bool(overrides) or bool(axes))
    return run_sweep(plan, results, jobs=jobs, scheduler=scheduler, dask_local=dask_local,
                     force=force, progress=progress, shared_results=shared_results)
