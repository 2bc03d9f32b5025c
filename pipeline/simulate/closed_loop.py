"""The closed loop ẋ = f(x, κ(t, x), p) as compiled CasADi functions.

Parameters of the model, the formulation gains and the controller's numbers
form one vector ``p`` (names in ``param_names``): every compiled function takes
it as an input, so one compiled closed loop serves every parameter value.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass, field

import casadi as ca

from dde.mechanics.formulations.base import FirstOrderSystem


@dataclass
class ClosedLoop:
    fos: FirstOrderSystem
    controller: object
    t: ca.SX
    p: ca.SX
    param_names: list[str]
    u: ca.SX  # input expression of (t, x, p)
    rhs: ca.SX | None  # ẋ for ODE formulations
    residual: ca.SX | None  # F(t, x, ẋ, p) for implicit formulations
    reference: dict[str, ca.SX] = field(default_factory=dict)
    work: ca.SX | None = None  # (2,) quadratures: work of the inputs, energy dissipated
    xdot: ca.SX | None = None  # ẋ symbol of implicit systems (augmented)
    # integral metrics: name → integrand of (t, x, p), integrated by CVODES as quadratures
    # outside its error test (:func:`integrands`; docs/output-format.md, "Integrals")
    integrands: dict[str, ca.SX] = field(default_factory=dict)
    _cache: dict = field(default_factory=dict)

    @property
    def x(self) -> ca.SX:
        """Integrated state: the formulation's state followed by the two work quadratures."""
        return ca.vertcat(self.fos.x, self.work)

    @property
    def nx(self) -> int:
        return self.fos.nx

    def mapped(self, name: str, n: int) -> ca.Function:
        """``function(name)`` evaluated column-wise over n samples (cached per n).

        Making the map of n samples counts n evaluations for the compile cost model,
        once per n (:meth:`note_once`), except inside :meth:`counted_apart`."""
        key = ("map", name, n)
        if key not in self._cache:
            from dde.simulate.compiled import maybe_compiled

            f = self.function(name)
            if name in ("outputs", "u", "residuals"):  # evaluated on every output sample
                f = maybe_compiled(f, "auto", jacobian=False)
                if not self.__dict__.get("_apart"):
                    self._note(name, f, n)
            self._cache[key] = f.map(n)
        return self._cache[key]

    def _note(self, name: str, f: ca.Function, n: int) -> None:
        from dde.simulate.compiled import note_evaluations

        if ("noted", name, n) not in self._cache:
            note_evaluations(f, n)
            self._cache[("noted", name, n)] = True

    def note_once(self, name: str, n: int) -> None:
        """Count ``n`` evaluations of ``name`` as making its map of n samples does (once
        per n): a run that evaluates its outputs chunk by chunk (``simulate``) counts
        its whole grid, as one evaluation of every sample did before."""
        if ("map", name, n) in self._cache:
            return
        from dde.simulate.compiled import maybe_compiled

        self._note(name, maybe_compiled(self.function(name), "auto", jacobian=False), n)

    @contextlib.contextmanager
    def counted_apart(self) -> Iterator[None]:
        """Maps made inside the block count no evaluations (the caller counts them)."""
        before = self.__dict__.get("_apart", False)
        self.__dict__["_apart"] = True
        try:
            yield
        finally:
            self.__dict__["_apart"] = before

    def function(self, name: str) -> ca.Function:
        """Compiled functions, built once: rhs, jac, u, outputs, residual, reference."""
        if name in self._cache:
            return self._cache[name]
        fos, t, x, p = self.fos, self.t, self.x, self.p
        outs = fos.outputs()
        sub = lambda e: ca.substitute(e, fos.u, self.u)  # noqa: E731
        if name == "rhs":
            f = ca.Function("rhs", [t, x, p], [self.rhs])
        elif name == "jac":
            f = ca.Function("rhs_jacobian", [t, x, p], [ca.jacobian(self.rhs, x)])
        elif name == "residuals":
            f = ca.Function("residuals", [t, x, p], [outs["holonomic"], outs["nonholonomic"]])
        elif name == "u":
            f = ca.Function("u", [t, x, p], [self.u])
        elif name == "outputs":
            f = ca.Function(
                "outputs",
                [t, x, p],
                [outs["holonomic"], outs["nonholonomic"], outs["energy"], sub(outs["multipliers"])],
            )
        elif name == "residual":
            f = ca.Function("residual", [t, x, self.xdot, p], [self.residual])
        elif name == "residual_jac":
            cj = ca.SX.sym("cj")
            J = ca.jacobian(self.residual, x) + cj * ca.jacobian(self.residual, self.xdot)
            f = ca.Function("residual_jac", [t, x, self.xdot, p, cj], [J])
        elif name == "reference":
            vals = list(self.reference.values()) or [ca.SX(0, 1)]
            f = ca.Function("reference", [t, p], vals)
        else:
            raise KeyError(name)
        self._cache[name] = f
        return f


def integrands(fos: FirstOrderSystem, u: ca.SX, reference: dict[str, ca.SX]
               ) -> dict[str, ca.SX]:
    """The integrands of a run's integral metrics: ``effort_<input>`` = u_i² (the effort
    ∫ u_i² dt) and, for every reference ``<state>_desired`` of a state,
    ``sq_err_<state>`` = (x_i − x_i,desired)² (the tracking integral whose root mean is
    ``rms_err_<state>``)."""
    out = {f"effort_{n}": u[i] ** 2 for i, n in enumerate(fos.input_names)}
    for name, expr in reference.items():
        state = name.removesuffix("_desired")
        if name.endswith("_desired") and state in fos.state_names:
            out[f"sq_err_{state}"] = (fos.x[fos.state_names.index(state)] - expr) ** 2
    return out


def close_loop(fos: FirstOrderSystem, controller) -> ClosedLoop:
    """Substitute the controller's law for the inputs of ``fos``."""
    t = ca.SX.sym("t")
    c_params = controller.parameters()
    c_syms = {n: ca.SX.sym(n) for n in c_params}

    def lookup(name: str):
        return c_syms[name]

    u = controller.expression(t, fos, lookup)
    if u.numel() != fos.nu:
        raise ValueError(f"controller gives {u.numel()} inputs, model has {fos.nu}")
    p = ca.vertcat(fos.p, *c_syms.values())
    names = fos.parameter_names + list(c_params)
    s = fos.eom.system
    # power of the generalized inputs (τ · B_uᵀ q̇) and dissipated power (∂D/∂q̇ · q̇)
    power_in = ca.dot(fos.eom.Bu @ u, fos.qd)
    power_diss = fos.substitute_qqd(ca.dot(ca.gradient(s.dissipation, s.qd), s.qd))
    work = ca.SX.sym("work", 2)
    quad = ca.vertcat(power_in, power_diss)
    rhs = ca.vertcat(ca.substitute(fos.rhs, fos.u, u), quad)
    residual = None
    reference = controller.reference(t, fos, lookup)
    loop = ClosedLoop(fos, controller, t, p, names, u, rhs, residual, reference, work,
                      integrands=integrands(fos, u, reference))
    if fos.residual is not None:
        wdot = ca.SX.sym("work_dot", 2)
        loop.xdot = ca.vertcat(fos.xdot, wdot)
        loop.residual = ca.vertcat(ca.substitute(fos.residual, fos.u, u), wdot - quad)
    return loop
