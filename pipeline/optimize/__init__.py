"""The optimization kind: a spec with an ``optimize:`` section (``dde optimize``, or any
command that runs specs) — the optimal-control problem on the model, its solve by
collocation, the replay by ``dde run`` and the correction by the replay
(docs/optimize.md; the kind is :mod:`pipeline.optimize.kind`).

The package is callable: ``pipeline.optimize(spec, ...)`` is
:func:`pipeline.optimize.api.optimize` (``pipeline.optimize`` is both this package and the
public function, whatever was imported first).
"""

import sys
import types


class _CallablePackage(types.ModuleType):
    def __call__(self, *args, **kwargs):
        from pipeline.optimize.api import optimize

        return optimize(*args, **kwargs)


sys.modules[__name__].__class__ = _CallablePackage
