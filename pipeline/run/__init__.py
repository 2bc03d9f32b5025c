"""The run floor: assemble a spec into an experiment (``assemble``), run it (``single``),
sweep it (``sweep``, ``executors``), run every thesis experiment (``reproduce``), and the
Python API (``api``).

The package is callable: ``dde.run(spec, overrides, out=...)`` is
:func:`dde.run.api.run` (``dde.run`` is both this package and the public
function, whatever was imported first).
"""

import sys
import types


class _CallablePackage(types.ModuleType):
    def __call__(self, *args, **kwargs):
        from dde.run.api import run

        return run(*args, **kwargs)


sys.modules[__name__].__class__ = _CallablePackage
