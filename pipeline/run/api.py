"""The Python API behind ``import dde``: load a spec, run it, sweep it, read results.

    import dde

    spec = dde.load_spec("experiments/fig-4.2-wheel2d-flat.yaml", {"horizon.t_end": 5})
    result = dde.run(spec, out="scratch/wheel")       # or a path, or a raw dict
    df = result.frame()                               # states, inputs, ... indexed by time
    result.summary["energy_drift_rel"]

Every call goes through the same path as ``dde run`` (validation, ``spec_hash``,
atomic outputs): a result computed here is the result the CLI would write.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dde.errors import SpecError
from dde.spec import apply_overrides
from dde.spec import load_spec as _load_raw
from dde.spec.schema import Spec, validate_structure

SpecLike = str | Path | Mapping[str, Any] | Spec


def _override_items(overrides: Mapping[str, Any] | list[str] | None) -> list[str]:
    """``{"model.params.k": 500}`` or ``["model.params.k=500"]`` as override strings."""
    if overrides is None:
        return []
    if isinstance(overrides, Mapping):
        import json

        return [f"{k}={json.dumps(v) if not isinstance(v, str) else v}"
                for k, v in overrides.items()]
    return [str(o) for o in overrides]


def _raw(spec: SpecLike, overrides: Mapping[str, Any] | list[str] | None) -> dict:
    """The raw spec dict of a path, a mapping or a validated :class:`Spec`, overridden."""
    items = _override_items(overrides)
    if isinstance(spec, (str, Path)):
        return _load_raw(spec, items)
    if isinstance(spec, Spec):
        raw = spec.model_dump(by_alias=True, exclude_none=True)
    elif isinstance(spec, Mapping):
        raw = dict(spec)
    else:
        raise SpecError("", "a spec is a path, a mapping or a pipeline.Spec",
                        type(spec).__name__)
    return apply_overrides(raw, items)


def load_spec(spec: SpecLike, overrides: Mapping[str, Any] | list[str] | None = None) -> Spec:
    """A validated :class:`Spec` (``extends`` merged, ``overrides`` applied).

    Structure only (types, ranges, unknown keys): model parameters, controller and
    terrain sections are checked when the spec is run.
    """
    return validate_structure(_raw(spec, overrides))


@dataclass
class Result:
    """One finished run: its folder, resolved spec and summary; arrays on demand."""

    path: Path
    spec: dict
    summary: dict
    spec_hash: str
    skipped: bool = False
    _trajectory: Any = field(default=None, repr=False)
    trajectory_file: str = "trajectory.h5"  # in the folder (an optimization's replay/...)
    kind: str = "simulation"

    @property
    def name(self) -> str:
        return str(self.spec.get("name", self.path.name))

    def trajectory(self):
        """The :class:`~dde.simulate.trajectory.Trajectory` read from trajectory.h5."""
        if self._trajectory is None:
            from dde.io.hdf5 import read_trajectory

            self._trajectory, _ = read_trajectory(self.path / self.trajectory_file)
        return self._trajectory

    def frame(self):
        """A pandas DataFrame indexed by ``time`` [s]: every state, input, multiplier,
        constraint residual, the energy and work integrals and the references
        (:func:`dde.io.hdf5.trajectory_frame`)."""
        from dde.io.hdf5 import frame_of

        return frame_of(self.trajectory())

    def to_xarray(self):
        """An ``xarray.Dataset`` (needs the ``xarray`` extra) laid out as the HDF5 file:
        ``state`` (time, state_name), ``input``, ``multipliers``, ``residual_holonomic``,
        ``residual_nonholonomic`` with their labels and per-column units as coordinates
        (``state_unit``, ...), ``energy``, ``work_input``, ``work_dissipated`` and
        ``reference_<name>``, each with ``units``; the root attributes in ``.attrs``
        (:func:`dde.io.hdf5.dataset_of`). ``ds.state.sel(state_name="x")``."""
        from dde.io.hdf5 import dataset_of, read_trajectory

        traj, attrs = read_trajectory(self.path / self.trajectory_file)
        return dataset_of(traj, attrs)

    def plot(self, path: str | Path | None = None):
        """A quick-look figure of the run (a matplotlib Figure): its path (y against x,
        with the reference path where the run has one), its states grouped by unit, its
        inputs and its constraint residuals, each axis labelled with its unit
        (:func:`dde.figures.quicklook.quicklook`). ``path``: also save it there (the
        format from the suffix: .png, .svg, .pdf)."""
        from dde.figures.quicklook import quicklook

        fig = quicklook(self.trajectory(), f"{self.name} ({self.kind})")
        if path is not None:
            Path(path).parent.mkdir(parents=True, exist_ok=True)
            fig.savefig(path)
        return fig


def _summary(folder: Path) -> dict:
    """The result's summary row, an empty cell as None."""
    import math

    from dde.io.summary import read_summary

    row = read_summary(folder) or {}
    return {k: None if isinstance(v, float) and math.isnan(v) else v for k, v in row.items()}


def load_result(path: str | Path) -> Result:
    """The result in ``results/<name>`` (a run folder or its trajectory.h5)."""
    import yaml

    from dde.io.store import read_capped, read_record

    folder = Path(path)
    if folder.suffix == ".h5":
        folder = folder.parent
    info = read_record(folder)
    if info is None:
        raise SpecError("path", "not a dde result (no run.json)", str(folder))
    spec_file = folder / "spec.yaml"
    try:  # a size cap, as for every record dde reads back
        spec = yaml.safe_load(read_capped(spec_file)) if spec_file.is_file() else {}
    except (OSError, ValueError, yaml.YAMLError, RecursionError):
        spec = {}
    return Result(folder, spec, _summary(folder), str(info.get("spec_hash", "")),
                  trajectory_file=str(info.get("trajectory") or "trajectory.h5"))


def run(spec: SpecLike, overrides: Mapping[str, Any] | list[str] | None = None, *,
        out: str | Path | None = None, force: bool = False, recording: bool | None = None,
        results: str | Path = "results", quick: bool = False,
        options: Mapping[str, Any] | None = None) -> Result:
    """Run one spec as ``dde run`` does — whatever its kind: a simulation, or an
    optimization for a spec with an ``optimize:`` section — and return its
    :class:`Result`.

    ``overrides`` are dotted keys (``{"model.params.k": 500}``); ``out`` is the result
    folder (default ``<results>/<name>``, or ``<results>/<name>+<short spec_hash>`` when
    there are overrides: the canonical result is never written over); an unchanged spec
    is not rerun unless ``force``; ``recording=False`` skips the rerun recording;
    ``quick``: the kind's QUICK version (``make reproduce QUICK=1``); ``options``: what
    only one kind reads (``{"replay": False}``). Raises
    :class:`~dde.errors.SpecError` for bad input and
    :class:`~dde.errors.SimulationFailure` for a numerical failure.
    """
    from dde.run.job import JobOptions, run_one
    from dde.spec.kinds import kind_of
    from dde.threads import blas_threads

    items = _override_items(overrides)
    base_dir = _spec_folder(spec)
    with blas_threads(1):
        raw = _raw(spec, overrides)
        kind = kind_of(raw)
        if quick:
            raw = kind.quick(raw)
        job = kind.prepare(raw, JobOptions(recording, base_dir, dict(options or {})))
        res = run_one(job, out=out, force=force, results_root=Path(results),
                      variant=bool(items),
                      invocation={"api": "dde.run", "spec": str(spec) if isinstance(
                          spec, (str, Path)) else "<in memory>", "overrides": items})
    summary = res.summary if res.summary is not None else _summary(res.folder)
    record = res.record or {}
    return Result(res.folder, job.resolved, dict(summary), res.key, res.skipped,
                  res.trajectory if record.get("trajectory") == "trajectory.h5" else None,
                  trajectory_file=str(record.get("trajectory") or "trajectory.h5"),
                  kind=job.kind.name)


def _spec_folder(spec: SpecLike) -> Path | None:
    """The folder of a spec given by path (its relative file names); None otherwise."""
    if isinstance(spec, (str, Path)):
        from dde.spec import thesis

        return Path(thesis.resolve(spec)).resolve().parent
    return None
