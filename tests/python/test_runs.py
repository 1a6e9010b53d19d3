"""suite() and identify() do what their commands do: a suite's runs are the runs of the same
scenario and seed, and identify() writes the arm file the command writes for the same options."""
import json
import os

import numpy as np

import softmpc
from conftest import cli, write_scenario

DATA = os.path.join(os.path.dirname(__file__), "..", "..", "data", "sopra")


def test_suite_runs_are_the_single_runs(tmp_path):
    scenario = write_scenario(tmp_path / "short_circle.yaml", duration_s=0.4)
    suite = tmp_path / "two_seeds.yaml"
    suite.write_text(json.dumps({"name": "two_seeds", "scenarios": [str(scenario)],
                                 "seeds": [4, 5]}))
    summary = softmpc.suite(suite, tmp_path / "suite", jobs=2)
    assert (summary["total"], summary["completed"], summary["failed"]) == (2, 2, 0)
    assert summary["reported"] and len(summary["runs"]) == 2
    logs = [softmpc.read_run(d)["log"] for d in summary["runs"]]
    assert not np.array_equal(logs[0]["p_meas0_Pa"], logs[1]["p_meas0_Pa"])  # two seeds
    for seed, log in zip((4, 5), logs):
        single = softmpc.run(scenario, seed=seed)["log"]
        assert single["status"] == log["status"]
        for key, column in single.items():
            if key not in ("status", "solve_ms"):
                assert np.array_equal(column, log[key]), key


def test_identify_writes_what_the_command_writes(tmp_path, softmpc_bin):
    log = os.path.join(DATA, "valve_step_log.csv")
    code, out, err = cli(softmpc_bin, "identify", "--log", log, "--fit", "pressure",
                         "--holdout", "last-step", "--huber", "300", "--out",
                         tmp_path / "cli.yaml")
    assert code == 0, err
    result = softmpc.identify(log, "pressure", tmp_path / "py.yaml", holdout="last-step",
                              huber=300)
    assert (tmp_path / "py.yaml").read_bytes() == (tmp_path / "cli.yaml").read_bytes()
    assert result["arm"] == str(tmp_path / "py.yaml")
    assert result["model"].nq == softmpc.ArmModel.load("config/arms/sopra.yaml").nq
