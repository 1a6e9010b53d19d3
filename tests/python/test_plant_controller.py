"""make_plant and make_controller build what the scenarios build, from a dict or a YAML file
alike; a plant's state restores exactly; the mismatch options reach the physics."""
import json

import numpy as np
import pytest

import softmpc

PRESSURES = np.array([30e3, 0.0, 0.0, 0.0, 20e3, 0.0])  # Pa, chambers 0..5


def hold(plant, pressures, seconds, dt=0.01):
    for _ in range(int(round(seconds / dt))):
        assert plant.step(pressures, dt) == "ok"
    return plant.measure()


def test_plant_from_a_file_is_the_plant_from_the_dict(tmp_path):
    spec = {"type": "cvode", "options": {"sensor": {"position_noise_m": 1e-4, "seed": 9}},
            "seed": 7}
    (tmp_path / "plant.yaml").write_text(json.dumps(spec))
    a = hold(softmpc.make_plant(spec), PRESSURES, 0.5)
    b = hold(softmpc.make_plant(tmp_path / "plant.yaml"), PRESSURES, 0.5)
    assert np.array_equal(a.tip, b.tip) and np.array_equal(a.q_true, b.q_true)
    # The spec's seed (the run seed) drives the noise, as in a scenario.
    c = hold(softmpc.make_plant({**spec, "seed": 8}), PRESSURES, 0.5)
    assert np.array_equal(a.q_true, c.q_true) and not np.array_equal(a.tip, c.tip)


def test_a_restored_state_continues_exactly():
    plant = softmpc.make_plant({"type": "cvode"})
    hold(plant, PRESSURES, 0.3)
    saved = plant.state()
    first = hold(plant, 0.5 * PRESSURES, 0.3)
    plant.reset(saved)
    assert plant.time == saved.time_s
    again = hold(plant, 0.5 * PRESSURES, 0.3)
    assert np.array_equal(first.q_true, again.q_true) and first.time_s == again.time_s


def test_a_stiffer_plant_bends_less():
    matched = hold(softmpc.make_plant({"type": "cvode"}), PRESSURES, 3.0)
    stiffer = hold(softmpc.make_plant({"type": "cvode", "options": {
        "mismatch": {"stiffness_scale": 1.2}}}), PRESSURES, 3.0)
    bend = lambda m: np.linalg.norm(m.q_true)  # noqa: E731
    assert bend(matched) > 0.1 and np.linalg.norm(matched.dq_true) < 1e-2  # settled, bent
    # Statics K q + g(q) = A p: the stiffness alone would give 1/1.2 of the curvature; gravity,
    # which pulls the hanging arm straight, is the same in both and keeps the ratio above that.
    assert 1 / 1.2 < bend(stiffer) / bend(matched) < 0.95


def test_controller_from_a_file_is_the_controller_from_the_dict(tmp_path):
    options = {"period_s": 1 / 15, "horizon": 5}
    (tmp_path / "mpc.yaml").write_text(json.dumps(options))
    plant = softmpc.make_plant({"type": "cvode"})
    m = plant.measure()
    obs = softmpc.Observation(q=m.q_true, dq=m.dq_true, chamber_pressures=m.chamber_pressures,
                              tip=m.tip)
    ref = np.tile([0.05, 0.0, -0.27], (6, 1))
    commands = []
    for opts in (options, tmp_path / "mpc.yaml"):
        ctrl = softmpc.make_controller("robust_mpc", opts)
        assert ctrl.horizon == 5
        ctrl.reset(obs)
        command, stats = ctrl.compute(obs, ref)
        assert stats["status"] in ("solved", "acceptable")
        commands.append(command["chamber_pressures"])
    assert np.array_equal(commands[0], commands[1])
    assert np.all(commands[0] >= 0) and np.any(commands[0] > 0)  # it pushes towards +x


@pytest.mark.parametrize("kind", ["osc", "inverse_dynamics", "curvature_pid"])
def test_the_labs_controllers_hold_a_target_from_python(kind):
    """make_controller('osc', ...) like the others: its own rate, the preview it reads, and a
    closed loop on the plant that reaches a static target."""
    ctrl = softmpc.make_controller(kind, {"kp_per_s2": 120.0} if kind == "osc" else None)
    assert ctrl.name == kind and ctrl.horizon == 0
    assert ctrl.period == pytest.approx(1 / 80 if kind == "osc" else 1 / 50)
    assert ctrl.preview_steps == (0 if kind == "curvature_pid" else 2)
    plant = softmpc.make_plant({"type": "cvode"})
    target = np.array([0.05, 0.03, -0.27])
    ref = np.tile(target, (ctrl.preview_steps + 1, 1))
    m = plant.measure()
    start = np.linalg.norm(m.tip - target)  # 6 cm: the arm starts straight
    obs = lambda m: softmpc.Observation(q=m.q_true, dq=m.dq_true,  # noqa: E731
                                        chamber_pressures=m.chamber_pressures, tip=m.tip)
    ctrl.reset(obs(m))
    for _ in range(int(round(5.0 / ctrl.period))):
        command, stats = ctrl.compute(obs(m), ref)
        assert stats["status"] == "solved"
        assert np.all(command["chamber_pressures"] >= 0)
        assert np.all(command["chamber_pressures"] <= 65e3)
        assert plant.step(command["chamber_pressures"], ctrl.period) == "ok"
        m = plant.measure()
    # Closer by 3x in 5 s (the valves lag; the lab's gains are soft in the tip's vertical direction).
    assert np.linalg.norm(m.tip - target) < start / 3
    with pytest.raises(softmpc.ConfigError, match="kp_per_s2"):
        softmpc.make_controller("osc", {"kp_per_s2": -1.0})
    # The preview must have the rows the controller reads, no fewer and no more.
    for rows in (ctrl.preview_steps, ctrl.preview_steps + 2):
        if rows > 0:
            with pytest.raises(ValueError, match=f"reads {ctrl.preview_steps + 1} tip points"):
                ctrl.compute(obs(m), np.tile(target, (rows, 1)))


def test_estimator_on_motion_capture_frames():
    """The default estimator recovers q from the frames alone (a Measurement built as from a
    motion-capture system, no q_true in it), as it does on the plant's own measurement."""
    plant = softmpc.make_plant({"type": "cvode"})
    m = hold(plant, PRESSURES, 1.0)
    mocap = softmpc.Measurement(m.frames, m.chamber_pressures, time_s=m.time_s)
    assert mocap.q_true.size == 0 and np.array_equal(mocap.tip, m.tip)
    observations = []
    for measurement in (m, mocap):
        est = softmpc.make_estimator("default")
        est.reset(measurement)
        observations.append(est.update(measurement))
    assert np.array_equal(observations[0].q, observations[1].q)
    assert np.linalg.norm(m.q_true) > 0.1
    assert np.allclose(observations[1].q, m.q_true, atol=1e-6)
    truth = softmpc.make_estimator("truth")
    truth.reset(m)
    assert np.array_equal(truth.update(m).q, m.q_true)
    with pytest.raises(softmpc.ConfigError, match="unknown estimator type 'kalman'"):
        softmpc.make_estimator("kalman")
