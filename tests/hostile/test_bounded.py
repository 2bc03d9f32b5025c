"""The memory-hungry cases of the corpus through the real ``dde`` command, in a subprocess
with resource limits set by the test: address space (RLIMIT_AS) and CPU seconds
(RLIMIT_CPU), never wall clock. Each must exit 2 naming the field, with a peak resident
set (the child's own ru_maxrss) within 500 MB: refused before anything is allocated.

The child is started by a small trampoline interpreter, not forked from the test process:
Linux carries a process's peak resident set across exec, so a child forked from a
pytest worker that has grown to 570 MB reported 570 MB before it ran a line of dde."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from tests.hostile.corpus import CASES, materialize

BOUNDED = ["spec-dev-zero", "spec-dev-urandom", "spec-fifo", "spec-huge-sparse",
           "heightmap-header-1e10", "budget-gain-dt-1e-12", "budget-baumgarte-1e6",
           "budget-output-samples"]
ADDRESS_SPACE = 1_500_000_000  # bytes: casadi, numpy and h5py mapped, no big array
CPU_SECONDS = 60  # a hang becomes SIGXCPU, counted in CPU time
MAX_RSS_KB = 500_000
# python -c TRAMPOLINE REPORT ARGS...: fork, set the limits, exec dde with ARGS, wait, and
# write the child's exit status and peak RSS (kB) to REPORT as JSON
TRAMPOLINE = f"""
import json, os, resource, sys
report, args = sys.argv[1], sys.argv[2:]
pid = os.fork()
if pid == 0:
    resource.setrlimit(resource.RLIMIT_AS, ({ADDRESS_SPACE}, {ADDRESS_SPACE}))
    resource.setrlimit(resource.RLIMIT_CPU, ({CPU_SECONDS}, {CPU_SECONDS}))
    os.execv(sys.executable, [sys.executable, "-c",
                              "from dde.cli import main; main()", *args])
_, status, usage = os.wait4(pid, 0)  # bounded by RLIMIT_CPU, not a clock
with open(report, "w") as f:
    json.dump({{"code": os.waitstatus_to_exitcode(status), "maxrss": usage.ru_maxrss}}, f)
"""


@pytest.mark.parametrize("case", [c for c in CASES if c.id in BOUNDED],
                         ids=lambda c: c.id)
def test_refused_in_bounded_memory(case, tmp_path):
    materialize(case, tmp_path)
    cwd = tmp_path / case.cwd
    env = {**os.environ, "DDE_DEBUG": ""}
    log = tmp_path / "output.txt"
    report = tmp_path / "report.json"
    with open(log, "wb") as sink:
        subprocess.run([sys.executable, "-c", TRAMPOLINE, str(report), *case.argv], cwd=cwd,
                       stdout=sink, stderr=sink, env=env, check=True)
    child = json.loads(report.read_text())
    code = child["code"]
    text = log.read_bytes().decode(errors="replace")
    assert code == case.exit, f"{case.id}: {code} {text[-600:]}"
    assert "internal error" not in text
    for word in case.keywords:
        assert word in text, (case.id, text[-600:])
    assert not (cwd / "results").exists()
    assert child["maxrss"] < MAX_RSS_KB, (case.id, child["maxrss"])


