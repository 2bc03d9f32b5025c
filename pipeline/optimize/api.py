"""The Python API of the optimization kind: ``dde.optimize(spec)`` as ``dde optimize``
does (the same lifecycle as every run: :func:`dde.run.job.run_one`)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dde.errors import SpecError
from dde.run.api import Result, SpecLike, _override_items, _raw, _spec_folder, _summary


@dataclass
class OptimizeResult(Result):
    """A finished (or up-to-date) optimization: a :class:`~dde.run.api.Result` of its
    folder (``frame()``, ``to_xarray()``, ``plot()`` read the replay's trajectory,
    ``summary`` is the optimization's row), and ``info``, its ``optimize.json``.
    ``folder`` and ``key`` are ``path`` and ``spec_hash`` (the optimization's key)."""

    info: dict = field(default_factory=dict)

    @property
    def folder(self) -> Path:
        return self.path

    @property
    def key(self) -> str:
        return self.spec_hash

    def replay(self):
        """The replay's :class:`~dde.run.api.Result` (``<folder>/replay``)."""
        from dde.run.api import load_result

        return load_result(self.folder / "replay")


def optimize(spec: SpecLike, overrides: Mapping[str, Any] | list[str] | None = None, *,
             out: str | Path | None = None, force: bool = False, quick: bool = False,
             replay: bool = True, recording: bool | None = None,
             results: str | Path = "results") -> OptimizeResult:
    """Solve the ``optimize:`` problem of ``spec`` (a path, a mapping or a Spec) and replay
    it, as ``dde optimize`` does; see :mod:`dde.optimize.kind` for the folder.
    Raises :class:`~dde.errors.SpecError` for bad input (a spec without an
    ``optimize:`` section included) and :class:`~dde.errors.SimulationFailure` when
    IPOPT or the replay fails (the best iterate in ``<folder>-failed/``)."""
    from dde.optimize.kind import KIND
    from dde.run.job import JobOptions, run_one
    from dde.threads import blas_threads

    items = _override_items(overrides)
    with blas_threads(1):
        raw = _raw(spec, overrides)
        if not KIND.claims(raw):
            raise SpecError("optimize", "is required for dde optimize (the section describing "
                            "the optimal-control problem)")
        if quick:
            raw = KIND.quick(raw)
        job = KIND.prepare(raw, JobOptions(recording, _spec_folder(spec), {"replay": replay}))
        res = run_one(job, out=out, force=force, results_root=Path(results),
                      variant=bool(items),
                      invocation={"api": "dde.optimize", "spec": str(spec) if isinstance(
                          spec, (str, Path)) else "<in memory>", "overrides": items})
    from dde.io.store import load_json_capped  # a size cap, as for every record

    info = load_json_capped(res.folder / "optimize.json")[0] or {}
    record = res.record or {}
    summary = res.summary if res.summary is not None else _summary(res.folder)
    return OptimizeResult(res.folder, job.resolved, dict(summary), res.key, res.skipped,
                          trajectory_file=str(record.get("trajectory")
                                              or "replay/trajectory.h5"),
                          kind=job.kind.name, info=info)
