"""A closed loop stepped from Python gives the log of `softmpc run` for the same scenario and
seed (delay model none, no faults): every column but solve_ms (wall time) bit-identical.

The loop below mirrors RunClosedLoop (experiments/runner.h, steps 1-5) with the components the
run builds (softmpc.components): measure, estimate, preview, compute, hold and integrate in equal
steps of at most plant.step_s. The loop's monitor only withholds the tip on invalid or outlier
frames; the test checks from the run's meta.json that it never did."""
import math

import numpy as np

import softmpc
from conftest import cli, write_scenario


def python_loop(scenario_file, seed=None):
    c = softmpc.components(scenario_file, seed)
    s, plant, ctrl, est = c.scenario, c.plant, c.controller, c.estimator
    assert s.delay_model == "none" and not s.has_faults
    T, nc = s.control_period_s, 3 * plant.num_segments
    held = c.initial_command
    t_origin = plant.time
    cols = {k: [] for k in ("time_s", "ref", "tip", "q", "dq", "p_cmd", "p_meas", "status",
                            "fallback", "contacts")}

    def integrate(t0, t1, command):
        span = t1 - t0
        n = max(1, math.ceil(span / s.plant_step_s - 1e-6))
        contacts = 0
        for _ in range(n):
            assert plant.step(command, span / n) != "integrator_failure"
            contacts = max(contacts, plant.num_contacts)
        return contacts

    for k in range(s.control_steps):
        t = k * T
        m = plant.measure()
        if k == 0:
            est.reset(m)
        obs = est.update(m)
        if k == 0:
            ctrl.reset(obs)
        ref = softmpc.preview(s, t, ctrl.preview_steps)
        command, stats = ctrl.compute(obs, ref)
        p = command["chamber_pressures"]
        if p.shape == (nc,) and np.all(np.isfinite(p)):
            held = p
        contacts = integrate(t_origin + t, t_origin + (k + 1) * T, held)
        if k + 1 < s.control_steps:  # between steps, as the runner: the next step prepared
            ctrl.prepare(softmpc.preview(s, t + T, ctrl.preview_steps))
        for key, value in (("time_s", t), ("ref", ref[0]), ("tip", m.tip), ("q", obs.q),
                           ("dq", obs.dq), ("p_cmd", p), ("p_meas", m.chamber_pressures),
                           ("status", stats["status"]), ("fallback", float(stats["fallback"])),
                           ("contacts", float(contacts))):
            cols[key].append(value)
    return {k: (v if k == "status" else np.array(v)) for k, v in cols.items()}


def test_python_loop_reproduces_softmpc_run(tmp_path, softmpc_bin):
    scenario = write_scenario(tmp_path / "short_circle.yaml", seed=3)
    code, _, err = cli(softmpc_bin, "run", scenario, "--out", tmp_path / "cli", "--no-plots",
                       "--quiet")
    assert code == 0, err
    (run_dir,) = (tmp_path / "cli" / "runs").iterdir()
    ref = softmpc.read_run(run_dir)
    log = ref["log"]
    detections = ref["meta"].get("detections", {})
    assert detections.get("invalid_frames", 0) == 0 and detections.get("outlier_tip", 0) == 0

    py = python_loop(scenario)
    n = len(log["time_s"])
    assert n == 15 and len(py["time_s"]) == n
    nq, nc = py["q"].shape[1], py["p_cmd"].shape[1]
    assert np.array_equal(py["time_s"], log["time_s"])
    for i, axis in enumerate("xyz"):
        assert np.array_equal(py["ref"][:, i], log[f"ref_{axis}_m"])
        assert np.array_equal(py["tip"][:, i], log[f"tip_{axis}_m"]), f"tip_{axis}"
    for i in range(nq):
        assert np.array_equal(py["q"][:, i], log[f"q{i}_rad"]), f"q{i}"
        assert np.array_equal(py["dq"][:, i], log[f"dq{i}_radps"]), f"dq{i}"
    for i in range(nc):
        assert np.array_equal(py["p_cmd"][:, i], log[f"p_cmd{i}_Pa"]), f"p_cmd{i}"
        assert np.array_equal(py["p_meas"][:, i], log[f"p_meas{i}_Pa"]), f"p_meas{i}"
    assert py["status"] == log["status"]
    assert np.array_equal(py["fallback"], log["fallback"])
    assert np.array_equal(py["contacts"], log["contacts"])
    assert not np.any(log["deadline_miss"])
    # The loop did something: the arm followed the moving reference with pressure applied.
    assert np.ptp(log["p_cmd0_Pa"]) > 0 and np.ptp(log["tip_x_m"]) > 1e-3


def test_the_seed_reaches_the_sensor_noise(tmp_path):
    """The comparison above would pass for a loop that ignored the seed if the log did too: two
    seeds give different measurements."""
    scenario = write_scenario(tmp_path / "short_circle.yaml", duration_s=0.2)
    a = python_loop(scenario, seed=1)
    b = python_loop(scenario, seed=2)
    assert not np.array_equal(a["p_meas"], b["p_meas"]) or not np.array_equal(a["tip"], b["tip"])


def test_python_run_is_the_cli_run(tmp_path, softmpc_bin):
    scenario = write_scenario(tmp_path / "short_circle.yaml", duration_s=0.4)
    code, _, err = cli(softmpc_bin, "run", scenario, "--out", tmp_path / "cli", "--no-plots",
                       "--quiet")
    assert code == 0, err
    (run_dir,) = (tmp_path / "cli" / "runs").iterdir()
    ref = softmpc.read_run(run_dir)
    py = softmpc.run(scenario, out=tmp_path / "py")
    assert set(py["log"]) == set(ref["log"])
    for key, column in ref["log"].items():
        if key != "solve_ms":
            assert np.array_equal(py["log"][key], column) if key != "status" \
                else py["log"][key] == column
    assert py["metrics"].keys() == ref["metrics"].keys()
    assert py["meta"]["scenario_hash"] == ref["meta"]["scenario_hash"] \
        if "scenario_hash" in ref["meta"] else True
