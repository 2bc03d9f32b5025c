"""dde sets its own BLAS thread count, whatever the caller's environment."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PROBE = ("import json; from threadpoolctl import threadpool_info; "
         "print(json.dumps([p['num_threads'] for p in threadpool_info() "
         "if p['user_api'] == 'blas']))")


def _blas_threads(code: str) -> list[int]:
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "2", "OMP_NUM_THREADS": "2"}
    out = subprocess.run([sys.executable, "-c", code + "; " + PROBE], capture_output=True,
                         text=True, cwd=REPO, env=env, check=True, timeout=120)
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("first", ["dde", "numpy"])
def test_one_blas_thread_whatever_the_environment(first):
    """Before numpy loads (the dde command) and after (a notebook that imported numpy)."""
    pre = "import numpy; " if first == "numpy" else ""
    threads = _blas_threads(pre + "from dde.threads import single_threaded_blas; "
                            "single_threaded_blas(); import numpy")
    assert threads and all(n == 1 for n in threads), threads


def test_the_environment_alone_would_give_more():
    """The check is not vacuous: without dde's setting the caller's 2 threads apply."""
    assert max(_blas_threads("import numpy")) == 2


def test_the_api_limits_threads_only_inside_its_calls():
    from threadpoolctl import threadpool_info

    from dde.threads import blas_threads

    before = [p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"]
    with blas_threads(1):
        inside = [p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"]
    after = [p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"]
    assert all(n == 1 for n in inside) and after == before
