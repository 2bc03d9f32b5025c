"""The checks of an ``optimize:`` section that need the model's names and sizes but nothing
built: run by the kind's ``prepare``, so ``dde validate`` refuses what ``dde optimize``
refuses, before anything is derived, designed, allocated or written (issue 31;
docs/reliability.md, "Threat model").

- names: decision signals (a model input, or a set-point ``<coord>_desired`` of the
  controller's pd laws), effort weights, terminal targets, state bounds and the
  tracking states; an ODE formulation for the explicit transcription;
- times: the window within the horizon, a bisection's lower end below the first T;
- the size budget of the collocation problem (``limits.nlp_variables`` and
  ``limits.memory_mb``: :func:`dde.spec.limits.check_collocation`), from the mesh, the
  degree, the states and the decision coefficients;
- ``optimize.guess.run``: confined like ``extends`` and heightmap files (the folder tree
  of the spec, the working directory, the shipped experiments), its ``trajectory.h5``
  checked like ``dde show`` checks a trajectory (:mod:`dde.io.h5check`), and its states
  the model's.

Every error of these is reported in one pass, in file order (``dde.errors.raise_all``).
``build_problem`` checks the names again (what only the designed controller reveals: a
planned controller's laws, the tracking references).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from dde.errors import SpecError, raise_all
from dde.spec.optimize import OptimizeConfig

EXPLICIT = ["baumgarte", "lambda_dot", "differentiated", "yun_sarkar"]


def setpoints(ctrl: Any, coords: list[str]) -> list[str] | None:
    """The set-points ``<coord>_desired`` the controller section offers, from the section
    alone: a ``pd`` section's laws; None when only its design knows them (a planned
    controller, a subclass of the pd law): any coordinate's then."""
    from dde.controllers.base import CONTROLLERS
    from dde.controllers.pd import PDController
    from dde.planners import PLANNERS

    kind = ctrl.get("type", "constant") if isinstance(ctrl, dict) else None
    if kind == "pd":
        laws = ctrl.get("laws")
        if isinstance(laws, dict):  # a law's coordinate defaults to its input's (tau_x: x)
            return [f"{law.get('coordinate') or str(name).removeprefix('tau_')}_desired"
                    for name, law in laws.items() if isinstance(law, dict)]
        return []
    if not isinstance(kind, str):
        return []
    if kind in PLANNERS:
        return None
    try:
        cls = CONTROLLERS.get(kind)
    except LookupError:
        return []
    return None if isinstance(cls, type) and issubclass(cls, PDController) else []


def check_section(built, cfg: OptimizeConfig, raw: dict, base_dir: Path | None = None
                  ) -> None:
    """Every cheap error of the section ``cfg`` of the resolved spec ``built`` (raw:
    ``raw``; see the module docstring), raised together in file order."""
    from dde.run.assemble import _state_names
    from dde.spec.limits import check_collocation

    parts = built._parts
    system, method = parts["system"], parts["method"]
    states = _state_names(system, method)
    inputs = list(system.input_names)
    coords = list(system.coordinate_names)
    errors: list[SpecError] = []
    # the implicit transcription (the default) collocates every formulation's mass-matrix
    # DAE, gear's index-1 form included (issue 29); the explicit one needs an ODE
    if cfg.transcription == "explicit" and method not in EXPLICIT:
        errors.append(SpecError("formulation.method", "the explicit transcription needs an "
                                "ODE formulation (the implicit one collocates every "
                                "formulation)", method, EXPLICIT))
    offered = setpoints(built.resolved.get("controller"), coords)
    valid = inputs + (offered if offered is not None else [f"{c}_desired" for c in coords])
    for name in cfg.inputs:
        if name not in valid:
            errors.append(SpecError(f"optimize.inputs.{name}", "not a model input nor a "
                                    "set-point <coord>_desired of the controller's pd laws",
                                    name, valid))
    obj = cfg.objective
    for name in (obj.effort if obj else {}):
        if name not in inputs and name not in cfg.inputs:
            errors.append(SpecError(f"optimize.objective.effort.{name}", "neither a model "
                                    "input nor a decision signal", name,
                                    inputs + list(cfg.inputs)))
    for name in (obj.rate if obj else {}):
        if name not in cfg.inputs:
            errors.append(SpecError(f"optimize.objective.rate.{name}", "not a decision "
                                    "signal", name, list(cfg.inputs)))
    for key, where in (("terminal", cfg.terminal), ("bounds", cfg.bounds)):
        for name in where:
            if name not in states:
                errors.append(SpecError(f"optimize.{key}.{name}", "unknown state", name,
                                        states))
    if obj is not None and obj.tracking is not None and obj.tracking.weight > 0:
        for key in (obj.tracking.state_x, obj.tracking.state_y):
            if key not in states:
                errors.append(SpecError("optimize.objective.tracking", "unknown state", key,
                                        states))
    ft = cfg.final_time
    if ft is not None and ft.free and not (obj and obj.time > 0) \
            and not (obj and (obj.effort or obj.rate
                              or (obj.tracking and obj.tracking.weight > 0))):
        errors.append(SpecError("optimize.objective", "a free final time needs an objective"))
    t_end = float(built.spec.horizon.t_end)
    t_start, t_stop = 0.0, t_end
    w = cfg.window
    if w is not None:
        t_start = float(w.start)
        t_stop = t_end if w.end is None else float(w.end)
        if t_stop > t_end * (1 + 1e-12):
            errors.append(SpecError("optimize.window.end", f"must be ≤ horizon.t_end "
                                    f"({t_end:g} s)", w.end))
        elif not t_start < t_stop:
            errors.append(SpecError("optimize.window.start", f"must be below the window's "
                                    f"end ({t_stop:g} s)", w.start))
    if ft is not None and ft.free and ft.search == "bisection" and not ft.lower < t_stop:
        errors.append(SpecError("optimize.final_time.lower", "must be below horizon.t_end "
                                "(the first, feasible, time of the bisection)", ft.lower))
    if isinstance(cfg.guess, dict):
        try:
            if "run" in cfg.guess:
                check_guess_run(cfg.guess["run"], states, base_dir)
            if "optimum" in cfg.guess:
                check_guess_optimum(cfg.guess["optimum"], base_dir)
        except SpecError as exc:
            errors.append(exc)
    if not errors:
        try:
            check_collocation(built.spec, cfg, len(states))
        except SpecError as exc:
            errors.append(exc)
    from dde.spec.schema import sort_errors

    raise_all(sort_errors(errors, raw))


def guess_file(value: str, base_dir: Path | None = None) -> Path:
    """The ``trajectory.h5`` of ``optimize.guess.run``, confined: the folder and the file
    (links resolved) inside the spec's folder tree, the working directory's or the
    shipped experiments (:mod:`dde.spec.confine`); relative to the working directory."""
    from dde.spec.confine import confine, known_roots

    roots = known_roots()
    if base_dir is not None and Path(base_dir).resolve() not in roots:
        roots = [Path(base_dir).resolve(), *roots]
    folder = confine(value, "optimize.guess.run", Path.cwd(), roots, "a result folder")
    return confine(folder / "trajectory.h5", "optimize.guess.run", Path.cwd(), roots,
                   "a result folder's trajectory.h5")


def check_guess_optimum(value: str, base_dir: Path | None = None) -> Path | None:
    """The ``optimization.h5`` of ``optimize.guess.optimum``, confined like
    ``optimize.guess.run`` (:func:`guess_file`'s roots) and, when it is there, checked: a
    regular file (no link), HDF5, its datasets within :mod:`dde.io.h5check`'s size caps.
    None when there is none yet (the spec's controller run is the guess then)."""
    import h5py

    from dde.io.h5check import MAX_DATASET_BYTES, MAX_OBJECTS
    from dde.spec.confine import confine, known_roots

    roots = known_roots()
    if base_dir is not None and Path(base_dir).resolve() not in roots:
        roots = [Path(base_dir).resolve(), *roots]
    field = "optimize.guess.optimum"
    folder = confine(value, field, Path.cwd(), roots, "an optimization's result folder")
    file = folder / "optimization.h5"
    if not file.exists() and not file.is_symlink():
        return None
    if file.is_symlink() or not file.is_file():
        raise SpecError(field, "optimization.h5 there is not a regular file", value)
    sizes: list[int] = []

    def visit(_name, obj):
        if isinstance(obj, h5py.Dataset):
            sizes.append(int(obj.size) * int(obj.dtype.itemsize))
        if len(sizes) > MAX_OBJECTS:
            return True
        return None

    try:
        with h5py.File(file, "r") as f:
            f.visititems(visit)
    except (OSError, KeyError, TypeError, ValueError) as exc:
        raise SpecError(field, f"not an optimization.h5 of dde "
                        f"({' '.join(str(exc).split())[:300]})", value) from None
    if len(sizes) > MAX_OBJECTS or any(b > MAX_DATASET_BYTES for b in sizes):
        raise SpecError(field, "optimization.h5 there is beyond the size caps of dde's "
                        "files", value)
    return file


def check_guess_run(value: str, states: list[str], base_dir: Path | None = None) -> Path:
    """:func:`guess_file`, checked as ``dde show`` checks a trajectory
    (:func:`dde.io.h5check.check_trajectory_file`: regular file, HDF5, sizes, no links,
    the layout) and holding the model's states; returns it."""
    import h5py

    from dde.io.h5check import TrajectoryFileError, check_trajectory_file
    from dde.io.hdf5 import _decode

    file = guess_file(value, base_dir)
    if not file.exists():
        raise SpecError("optimize.guess.run", "no trajectory.h5 there (run or optimize that "
                        "spec first)", value)
    try:
        check_trajectory_file(file)
        with h5py.File(file, "r") as f:
            names = [str(_decode(s)) for s in f["state"].attrs.get("names", [])]
    except (TrajectoryFileError, OSError, KeyError, TypeError, ValueError) as exc:
        raise SpecError("optimize.guess.run", f"not a dde trajectory file "
                        f"({' '.join(str(exc).split())[:300]})", value) from None
    if names != list(states):
        raise SpecError("optimize.guess.run", "the run's states are not this model's", value,
                        list(states))
    return file
