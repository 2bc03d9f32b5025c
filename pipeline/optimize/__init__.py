"""The optimization kind: a spec with an ``optimize:`` section (``dde optimize``, or any
command that runs specs) — the optimal-control problem on the model, its solve by
collocation, the replay by ``dde run`` and the correction by the replay
(docs/optimize.md; the kind is :mod:`dde.optimize.kind`).

The package is callable: ``dde.optimize(spec, ...)`` is
:func:`dde.optimize.api.optimize` (``dde.optimize`` is both this package and the
public function, whatever was imported first).
"""

import sys
import types


class _CallablePackage(types.ModuleType):
    def __call__(self, *args, **kwargs):
        from dde.optimize.api import optimize

        return optimize(*args, **kwargs)


sys.modules[__name__].__class__ = _CallablePackage
