"""Shared fixtures: the built command line (SOFTMPC_BIN, set by CTest) and short scenarios."""
import json
import os
import subprocess

import pytest

import softmpc


@pytest.fixture(scope="session")
def softmpc_bin():
    path = os.environ.get("SOFTMPC_BIN")
    if not path or not os.access(path, os.X_OK):
        pytest.fail("SOFTMPC_BIN must name the built softmpc executable (CTest sets it)")
    return path


def cli(softmpc_bin, *args):
    """Runs the command line; returns (exit code, stdout, stderr)."""
    p = subprocess.run([softmpc_bin, *map(str, args)], capture_output=True, text=True,
                       env={**os.environ, "SOFTMPC_DATA_DIR": softmpc.DATA_DIR})
    return p.returncode, p.stdout, p.stderr


def write_scenario(path, **overrides):
    """config/scenarios/circle.yaml (robust tube MPC on the CVODE plant) shortened to
    `duration_s` (default 1 s, 15 control steps), with sensor noise drawn from the seed, as a
    YAML (JSON) file."""
    doc = softmpc.load_scenario("config/scenarios/circle.yaml").to_dict()
    doc.update({"name": "short_circle", "duration_s": 1.0, "delay": {"model": "none"},
                "metrics": {"skip_s": 0.0, "max_lag_s": 0.2}})
    doc["plant"].setdefault("options", {})["sensor"] = {"position_noise_m": 2e-4,
                                                        "pressure_noise_pa": 100.0}
    doc.update(overrides)
    path.write_text(json.dumps(doc))
    return path
