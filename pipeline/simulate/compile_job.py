"""``python -m dde.simulate.compile_job KEY JACOBIAN``: build one library of the
compile cache in the background (started by :func:`dde.simulate.compiled.build_worthwhile`).

Reads the serialized function from ``dde_<KEY>.pending``, builds ``dde_<KEY>.so``
under the library's lock (a concurrent builder of the same key waits, then finds it
built) and removes the pending file. Runs detached: its output goes to ``dde_<KEY>.log``.
"""

from __future__ import annotations

import os
import sys


def main(argv: list[str]) -> int:
    os.nice(10)  # behind the user's foreground work
    key, jacobian = argv[0], argv[1] == "1"
    import casadi as ca

    from dde.simulate.compiled import cache_dir, compiled

    job = cache_dir() / f"dde_{key}.pending"
    try:
        f = ca.Function.deserialize(job.read_text())
        compiled(f, jacobian=jacobian, key=key)
    finally:
        job.unlink(missing_ok=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
