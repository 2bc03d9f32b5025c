"""The ``optimize.ipopt`` section: IPOPT's options by allow-list (docs/optimize.md,
docs/reliability.md "Threat model").

A spec is not trusted, and IPOPT's options are more than numbers: ``output_file`` writes
(and truncates) any file, ``option_file_name`` reads one and obeys it (``/etc/passwd``
printed its first line), ``hsllib`` loads a shared library, ``ma77_*`` write out-of-core
files. So the section is a typed schema of the numerical options a user may tune —
termination tolerances, iteration and time limits, barrier, initialization, line-search,
restoration, Hessian and linear-solver options — each checked for its type and IPOPT's
own range (taken from IPOPT 3.14's option documentation), a few capped lower where
IPOPT's range would let one value allocate without bound (``mumps_mem_percent``,
``limited_memory_max_history``). ``linear_solver`` is one of the solvers this CasADi
build can load (:func:`available_linear_solvers`). Anything else is refused (exit 2,
naming ``optimize.ipopt.<key>``, with "did you mean" for a near miss); file options are
named as such. And dde always passes ``option_file_name: ""``, so an ``ipopt.opt`` in the
working folder is never read (:data:`FORCED`).
"""

from __future__ import annotations

import difflib
import functools
import math
import os
import subprocess
import sys
from dataclasses import dataclass
from typing import Any

from dde.errors import SpecError

INT_MAX = 2**31 - 1  # IPOPT's Index is a C int
INF = math.inf


@dataclass(frozen=True)
class Option:
    """One allowed option: ``kind`` int, real or choice; the range ``low``..``high``
    (``low_open``/``high_open``: the bound itself excluded), or the ``choices``."""

    kind: str
    low: float = -INF
    high: float = INF
    low_open: bool = False
    high_open: bool = False
    choices: tuple[str, ...] = ()

    def describe(self) -> str:
        if self.kind == "choice":
            return "one of " + ", ".join(self.choices)
        what = "an integer" if self.kind == "int" else "a number"
        no_low = self.low == -INF
        no_high = self.high == INF or (self.kind == "int" and self.high == INT_MAX)
        if no_low and no_high:
            return f"{what} (finite)"
        if no_high:
            return f"{what} {'>' if self.low_open else '≥'} {self.low:g}"
        if no_low:
            return f"{what} {'<' if self.high_open else '≤'} {self.high:g}"
        return (f"{what} in {'(' if self.low_open else '['}{self.low:g}, {self.high:g}"
                f"{')' if self.high_open else ']'}")


def _real(low=-INF, high=INF, low_open=False, high_open=False) -> Option:
    return Option("real", low, high, low_open, high_open)


def _pos(high=INF, high_open=False) -> Option:  # 0 < x (< or ≤ high)
    return Option("real", 0.0, high, True, high_open)


def _nonneg(high=INF, high_open=False) -> Option:
    return Option("real", 0.0, high, False, high_open)


def _int(low=0, high=INT_MAX) -> Option:
    return Option("int", low, high)


def _choice(*values: str) -> Option:
    return Option("choice", choices=values)


YES_NO = _choice("yes", "no")

OPTIONS: dict[str, Option] = {
    # termination
    "tol": _pos(), "s_max": _pos(), "max_iter": _int(), "max_wall_time": _pos(),
    "max_cpu_time": _pos(), "dual_inf_tol": _pos(), "constr_viol_tol": _pos(),
    "compl_inf_tol": _pos(), "acceptable_tol": _pos(), "acceptable_iter": _int(),
    "acceptable_dual_inf_tol": _pos(), "acceptable_constr_viol_tol": _pos(),
    "acceptable_compl_inf_tol": _pos(), "acceptable_obj_change_tol": _nonneg(),
    "diverging_iterates_tol": _pos(), "mu_target": _nonneg(),
    # output (to the console only: output_file and file_print_level are file options)
    "print_level": _int(0, 12), "print_frequency_iter": _int(1), "print_frequency_time":
        _nonneg(), "print_timing_statistics": YES_NO, "print_info_string": YES_NO,
    "timing_statistics": YES_NO,
    # the NLP and its scaling
    "nlp_lower_bound_inf": _real(), "nlp_upper_bound_inf": _real(),
    "fixed_variable_treatment": _choice("make_parameter", "make_parameter_nodual",
                                        "make_constraint", "relax_bounds"),
    "kappa_d": _nonneg(), "bound_relax_factor": _nonneg(), "honor_original_bounds": YES_NO,
    "check_derivatives_for_naninf": YES_NO,
    "nlp_scaling_method": _choice("none", "gradient-based", "equilibration-based"),
    "obj_scaling_factor": _real(), "nlp_scaling_max_gradient": _pos(),
    "nlp_scaling_obj_target_gradient": _nonneg(),
    "nlp_scaling_constr_target_gradient": _nonneg(), "nlp_scaling_min_value": _nonneg(),
    # initialization and warm start
    "bound_push": _pos(), "bound_frac": _pos(0.5), "slack_bound_push": _pos(),
    "slack_bound_frac": _pos(0.5), "constr_mult_init_max": _nonneg(),
    "bound_mult_init_val": _pos(), "bound_mult_init_method": _choice("constant", "mu-based"),
    "least_square_init_primal": YES_NO, "least_square_init_duals": YES_NO,
    "warm_start_init_point": YES_NO, "warm_start_bound_push": _pos(),
    "warm_start_bound_frac": _pos(0.5), "warm_start_slack_bound_push": _pos(),
    "warm_start_slack_bound_frac": _pos(0.5), "warm_start_mult_bound_push": _pos(),
    "warm_start_mult_init_max": _real(),
    # the barrier parameter
    "mu_strategy": _choice("monotone", "adaptive"),
    "mu_oracle": _choice("probing", "loqo", "quality-function"),
    "fixed_mu_oracle": _choice("probing", "loqo", "quality-function", "average_compl"),
    "adaptive_mu_globalization": _choice("kkt-error", "obj-constr-filter",
                                         "never-monotone-mode"),
    "mu_init": _pos(), "mu_max_fact": _pos(), "mu_max": _pos(), "mu_min": _pos(),
    "barrier_tol_factor": _pos(), "mu_linear_decrease_factor": _pos(1.0, True),
    "mu_superlinear_decrease_power": _real(1.0, 2.0, True, True), "tau_min": _pos(1.0, True),
    "sigma_max": _pos(), "sigma_min": _nonneg(), "quality_function_max_section_steps": _int(),
    "adaptive_mu_kkterror_red_iters": _int(),
    # the line search
    "alpha_red_factor": _pos(1.0, True), "accept_every_trial_step": YES_NO,
    "accept_after_max_steps": _int(-1),
    "alpha_for_y": _choice("primal", "bound-mult", "min", "max", "full", "min-dual-infeas",
                           "safer-min-dual-infeas", "primal-and-full", "dual-and-full",
                           "acceptor"),
    "alpha_for_y_tol": _nonneg(), "tiny_step_tol": _nonneg(), "tiny_step_y_tol": _nonneg(),
    "watchdog_shortened_iter_trigger": _int(), "watchdog_trial_iter_max": _int(1),
    "max_soc": _int(), "kappa_soc": _pos(), "obj_max_inc": _real(1.0, INF, True),
    "max_filter_resets": _int(), "filter_reset_trigger": _int(1),
    "corrector_type": _choice("none", "affine", "primal-dual"), "recalc_y": YES_NO,
    "recalc_y_feas_tol": _pos(),
    # restoration
    "expect_infeasible_problem": YES_NO, "expect_infeasible_problem_ctol": _nonneg(),
    "expect_infeasible_problem_ytol": _pos(), "start_with_resto": YES_NO,
    "soft_resto_pderror_reduction_factor": _nonneg(), "max_soft_resto_iters": _int(),
    "required_infeasibility_reduction": _nonneg(1.0, True), "max_resto_iter": _int(),
    "resto_penalty_parameter": _pos(), "resto_proximity_weight": _nonneg(),
    "bound_mult_reset_threshold": _nonneg(), "constr_mult_reset_threshold": _nonneg(),
    # the step computation
    "linear_system_scaling": _choice("none", "slack-based"),
    "linear_scaling_on_demand": YES_NO, "mehrotra_algorithm": YES_NO,
    "fast_step_computation": YES_NO, "min_refinement_steps": _int(),
    "max_refinement_steps": _int(), "residual_ratio_max": _pos(),
    "residual_ratio_singular": _pos(), "residual_improvement_factor": _pos(),
    "neg_curv_test_tol": _nonneg(), "neg_curv_test_reg": YES_NO,
    "max_hessian_perturbation": _pos(), "min_hessian_perturbation": _nonneg(),
    "perturb_inc_fact_first": _real(1.0, INF, True), "perturb_inc_fact": _real(1.0, INF, True),
    "perturb_dec_fact": _pos(1.0, True), "first_hessian_perturbation": _pos(),
    "jacobian_regularization_value": _nonneg(), "jacobian_regularization_exponent": _nonneg(),
    "perturb_always_cd": YES_NO,
    # the Hessian (limited_memory_max_history capped: its memory grows with it)
    "hessian_approximation": _choice("exact", "limited-memory"),
    "hessian_approximation_space": _choice("nonlinear-variables", "all-variables"),
    "limited_memory_aug_solver": _choice("sherman-morrison", "extended"),
    "limited_memory_max_history": _int(0, 1000),
    "limited_memory_update_type": _choice("bfgs", "sr1"),
    "limited_memory_initialization": _choice("scalar1", "scalar2", "scalar3", "scalar4",
                                             "constant"),
    "limited_memory_init_val": _pos(), "limited_memory_init_val_max": _pos(),
    "limited_memory_init_val_min": _pos(), "limited_memory_max_skipping": _int(1),
    # the linear solver (mumps_mem_percent capped: MUMPS allocates its estimate times it)
    "linear_solver": _choice("mumps", "ma27", "ma57", "ma86", "ma97", "pardiso", "spral"),
    "mumps_pivtol": _nonneg(1.0), "mumps_pivtolmax": _nonneg(1.0),
    "mumps_mem_percent": _int(0, 10_000), "mumps_permuting_scaling": _int(0, 7),
    "mumps_pivot_order": _int(0, 7), "mumps_scaling": _int(-2, 77), "mumps_dep_tol": _real(),
    "ma27_pivtol": _pos(1.0, True), "ma27_pivtolmax": _pos(1.0, True),
    "ma57_pivtol": _pos(1.0, True), "ma57_pivtolmax": _pos(1.0, True),
    "ma57_pivot_order": _int(0, 5), "ma57_automatic_scaling": YES_NO,
}
"""The options a spec may set, with IPOPT 3.14's ranges (a few capped lower)."""

FILE_OPTIONS = frozenset({
    "output_file", "file_print_level", "file_append", "option_file_name",
    "print_options_documentation", "print_options_mode", "print_advanced_options",
    "print_user_options", "hsllib", "pardisolib", "ma77_file_size", "ma77_buffer_lpage",
    "ma77_buffer_npage", "ma77_maxstore", "derivative_test", "derivative_test_print_all",
    "sb"})
"""IPOPT options that read, write or load files, print IPOPT's own documentation, or
that dde sets itself (``sb``): refused with that reason."""

FORCED = {"option_file_name": ""}
"""What dde sets on every solve, after the spec's options
(:data:`dde.control.collocation.IPOPT_FORCED`, a floor below, is the one passed): IPOPT
reads no options file (an ``ipopt.opt`` in the working folder would otherwise change the
solve unseen, and its ``output_file`` line write anywhere)."""

PROBE_TIMEOUT_S = 120


@functools.cache
def linear_solver_available(name: str) -> bool:
    """Whether this CasADi build's IPOPT can load and use the linear solver ``name``:
    MUMPS is built in; the HSL solvers and Pardiso need their libraries (``libhsl.so``,
    ``libpardiso.so``) on the loader's path; SPRAL is compiled in or not. Anything but
    MUMPS is probed by a tiny solve in a child process (a solver that fails to load can
    crash the process that tries it: Pardiso did), once per process."""
    if name == "mumps":
        return True
    library = {"ma27": "libhsl.so", "ma57": "libhsl.so", "ma86": "libhsl.so",
               "ma97": "libhsl.so", "pardiso": "libpardiso.so"}.get(name)
    if library is not None:
        import ctypes

        try:
            ctypes.CDLL(library)
        except OSError:
            return False
    probe = ("import casadi as ca\nx = ca.MX.sym('x')\n"
             "s = ca.nlpsol('s', 'ipopt', {'x': x, 'f': (x - 1) ** 2, 'g': x}, "
             "{'print_time': False, 'ipopt.print_level': 0, 'ipopt.sb': 'yes', "
             f"'ipopt.option_file_name': '', 'ipopt.linear_solver': {name!r}}})\n"
             "s(x0=0, lbg=-1, ubg=2)\nprint(s.stats()['return_status'])\n")
    try:
        done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                              timeout=PROBE_TIMEOUT_S, stdin=subprocess.DEVNULL,
                              env={**os.environ, "OMP_NUM_THREADS": "1"})
    except (OSError, subprocess.SubprocessError):
        return False
    return done.returncode == 0 and done.stdout.strip().endswith("Solve_Succeeded")


def available_linear_solvers() -> list[str]:
    """The linear solvers of :data:`OPTIONS` this build can use (each probed)."""
    return [s for s in OPTIONS["linear_solver"].choices if linear_solver_available(s)]


def _suggest(key: str) -> str:
    close = difflib.get_close_matches(key, list(OPTIONS), n=1, cutoff=0.7)
    return f"; did you mean {close[0]!r}?" if close else ""


def _value(key: str, opt: Option, v: Any, path: str) -> Any:
    if opt.kind == "choice":
        if isinstance(v, bool) and opt.choices == YES_NO.choices:
            return "yes" if v else "no"
        if not isinstance(v, str) or v not in opt.choices:
            close = difflib.get_close_matches(str(v), opt.choices, n=1, cutoff=0.6) \
                if isinstance(v, str) else []
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise SpecError(path, f"must be {opt.describe()}{hint}", v, list(opt.choices))
        return v
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise SpecError(path, f"must be {opt.describe()} (IPOPT's range)", v)
    if not math.isfinite(v):
        raise SpecError(path, "must be finite", v)
    if opt.kind == "int":
        if v != int(v):
            raise SpecError(path, f"must be {opt.describe()} (IPOPT's range)", v)
        v = int(v)
    else:
        v = float(v)
    below = v <= opt.low if opt.low_open else v < opt.low
    above = v >= opt.high if opt.high_open else v > opt.high
    if below or above:
        raise SpecError(path, f"must be {opt.describe()} (IPOPT's range)", v)
    return v


def validate_ipopt(section: Any, path: str = "optimize.ipopt") -> dict:
    """The validated ``optimize.ipopt`` section: every key in :data:`OPTIONS` with a value
    of its type and range, ``linear_solver`` one this build has; SpecError naming
    ``<path>.<key>`` otherwise (exit 2, before anything is built)."""
    from dde.config import mapping

    out = {}
    for key, v in mapping(section, path).items():
        field = f"{path}.{key}"
        if not isinstance(key, str):
            raise SpecError(field, "must be an IPOPT option name", key)
        name = key.removeprefix("ipopt.")
        if name in FILE_OPTIONS:
            raise SpecError(field, "reads, writes or loads files, prints IPOPT's own "
                            "documentation, or is set by dde: refused (dde passes IPOPT "
                            "only the numerical options of its allow-list)", v)
        opt = OPTIONS.get(name)
        if opt is None:
            raise SpecError(field, f"not an IPOPT option dde passes on (an allow-list of "
                            f"numerical options; docs/optimize.md){_suggest(name)}", key)
        value = _value(name, opt, v, field)
        if name == "linear_solver" and not linear_solver_available(value):
            raise SpecError(field, "this linear solver is not available in this CasADi "
                            "build (its library cannot be loaded)", value,
                            available_linear_solvers())
        out[name] = value
    return out
