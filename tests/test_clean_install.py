"""A fresh ``pip install .`` (no extras) supervises a FakeAdapter run without IR-SIM, rosbags or
matplotlib: the core install is what the supervisor needs, no more.

It builds a virtual environment without the system's site-packages, so it needs the package
registry (or pip's cache) and up to two minutes: it runs where ``CI=true`` or
``VIGIA_CLEAN_VENV=1``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import venv
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
BUDGET = 120.0  # seconds for the install and the run together

pytestmark = pytest.mark.skipif(
    os.environ.get("CI") != "true" and os.environ.get("VIGIA_CLEAN_VENV") != "1",
    reason="builds a clean venv with pip (set VIGIA_CLEAN_VENV=1 or CI=true)")

RUN = textwrap.dedent("""
    import importlib.util
    import numpy as np
    import vigia.supervisor
    from vigia.formats import load_model
    from vigia.supervisor import FakeAdapter, SimulatedClock, Supervisor, Telemetry

    absent = [m for m in ("irsim", "rosbags", "matplotlib", "yaml")
              if importlib.util.find_spec(m) is not None]
    assert not absent, f"the core install pulled in {absent}"

    def blocked(t, action):  # stuck in front of a blockage: EPM should fire
        return Telemetry(t, 1.0, 0.1 * np.sin(t), 0.0, 0.0, 0.0, 0.3, 0.0,
                         np.array([[1.0, 0.0], [10.0, 0.0]]), (10.0, 0.0))

    clock = SimulatedClock()
    result = Supervisor(load_model("robot"), FakeAdapter(clock, blocked, until=30.0),
                        clock=clock).run(seed=0)
    assert result.reason.value == "finished", result.message
    assert any(a != "FP" for a in result.actions), result.actions
    print("ok", " ".join(result.actions))
""")


def test_a_clean_core_install_supervises_without_the_extras(tmp_path):
    env_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=True, system_site_packages=False).create(env_dir)
    python = env_dir / "bin" / "python"
    environment = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    install = subprocess.run(
        [str(python), "-m", "pip", "install", "-q", "--disable-pip-version-check", str(REPO)],
        capture_output=True, text=True, timeout=BUDGET, env=environment, cwd=tmp_path)
    assert install.returncode == 0, install.stderr[-3000:]
    run = subprocess.run([str(python), "-c", RUN], capture_output=True, text=True,
                         timeout=BUDGET, env=environment, cwd=tmp_path)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-3000:]
    assert run.stdout.startswith("ok ")
    assert sys.prefix != str(env_dir)
