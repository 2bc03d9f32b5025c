"""The ``optimize:`` specs of ``dde reproduce``, solved in a process of their own beside the
experiment pool.

IPOPT runs on one core; solved one after another in the reproduce process before the
pool started, they left the other core idle for ~10 min of a cold reproduce (the
minimum-time bisection 6.6 min, the Fig. 5.13 bump 2.6 min). :class:`SideOptimizations`
starts one spawned process that solves them in order (each as ``dde optimize`` does,
then its replay) while the pool runs the experiments; :meth:`results` waits for it.
The process pins the compiled tiers to the pool's snapshot, ignores SIGINT (the driver
handles Ctrl-C and kills it) and dies with the driver.
"""

from __future__ import annotations

import multiprocessing
import os
from pathlib import Path


def _solve_all(conn, paths: list[str], quick: bool, results: str,
               libraries: frozenset[str] | None, parent_pid: int) -> None:
    import signal

    from pipeline.run.executors import _die_with_parent

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the driver handles Ctrl-C
    _die_with_parent(parent_pid)
    from pipeline.run.optimize import run_optimization
    from pipeline.simulate import compiled
    from pipeline.threads import blas_threads

    compiled.pin(libraries)
    out = []
    with blas_threads(1):
        for path in paths:
            out.append(run_optimization(path, quick, Path(results)))
    conn.send(out)
    conn.close()


class SideOptimizations:
    """``run_optimization`` of every path, in order, in one spawned process."""

    def __init__(self, paths: list[Path], quick: bool, results: Path,
                 libraries: frozenset[str] | None):
        self.paths = [str(p) for p in paths]
        ctx = multiprocessing.get_context("spawn")
        self._conn, child = ctx.Pipe(duplex=False)
        self._proc = ctx.Process(target=_solve_all, name="dde-optimizations", args=(
            child, self.paths, quick, str(results), libraries, os.getpid()))
        self._proc.start()
        child.close()

    def results(self) -> list[tuple[str, str, str]]:
        """(path, status, message) per spec, once the process is done; a process that
        died without its answer fails every spec with its exit code."""
        try:
            out = self._conn.recv()
        except EOFError:
            out = None
        self._proc.join()
        if out is None:
            return [(p, "failed", f"the optimization process ended without a result "
                     f"(exit code {self._proc.exitcode})") for p in self.paths]
        return out

    def kill(self) -> None:
        if self._proc.is_alive():
            self._proc.kill()
        self._proc.join()
