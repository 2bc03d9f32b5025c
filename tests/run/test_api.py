"""The README's "From Python" snippet runs as printed, and the public face is lazy."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _snippet() -> str:
    text = (REPO / "README.md").read_text()
    section = text.split("## From Python", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_the_from_python_snippet_runs(tmp_path, monkeypatch):
    (tmp_path / "experiments").symlink_to(REPO / "experiments")
    monkeypatch.chdir(tmp_path)
    scope: dict = {}
    exec(compile(_snippet(), "README.md", "exec"), scope)  # noqa: S102 - our own README
    result = scope["result"]
    df = result.frame()
    assert df.index.name == "time" and df.index[-1] == pytest.approx(2.0)
    assert result.spec["model"]["params"]["k"] == 500.0
    assert (tmp_path / "scratch" / "wheel-k500" / "trajectory.h5").is_file()
    # the frame is the trajectory: energy balance closes to the integrator's tolerance
    balance = df["energy"] - df["energy"].iloc[0] - df["work_input"] + df["work_dissipated"]
    assert balance.abs().max() < 1e-6 * max(1.0, df["energy"].abs().max())


def test_import_dde_loads_nothing_heavy():
    code = ("import sys, dde; heavy = [m for m in ('casadi', 'scipy', 'pandas', 'rerun',"
            " 'dde.run.api') if m in sys.modules]; print(heavy)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=REPO, check=True)
    assert out.stdout.strip() == "[]"


def test_public_names_resolve():
    import dde

    for name in dde.__all__:
        assert getattr(dde, name) is not None, name
    assert callable(dde.run) and callable(dde.simulate) and callable(dde.optimize)
    import dde.run.single  # noqa: F401 - importing the room keeps the name callable

    assert callable(dde.run)
    with pytest.raises(AttributeError):
        dde.no_such_name  # noqa: B018
