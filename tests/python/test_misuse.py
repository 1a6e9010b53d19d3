"""Misuse raises with the reason instead of a silent wrong answer: an MPC's compute() on an
observation that is not later than the last one's, an observation without q (the Bullet
plant's measurement has no q_true), a non-finite command or preview; a command outside
[0, p_max] is applied clamped, with a ClampWarning naming the chamber and the limit."""
import warnings

import numpy as np
import pytest

import softmpc

TARGET = np.array([0.05, 0.0, -0.27])  # m


def observe(m, **changes):
    fields = dict(q=m.q_true, dq=m.dq_true, chamber_pressures=m.chamber_pressures, tip=m.tip,
                  time_s=m.time_s)
    fields.update(changes)
    return softmpc.Observation(**fields)


def test_compute_twice_on_one_observation_raises_saying_why():
    plant = softmpc.make_plant({"type": "cvode"})
    ctrl = softmpc.make_controller("robust_mpc", {"horizon": 5})
    ref = np.tile(TARGET, (ctrl.preview_steps + 1, 1))
    obs = observe(plant.measure())
    ctrl.reset(obs)
    assert ctrl.compute(obs, ref)[1]["status"] == "solved"
    # It returned invalid_input and a fallback, with no reason.
    with pytest.raises(ValueError, match=r"observation.time_s = 0 s is not after the previous "
                                         r"compute's 0 s.*robust_mpc.*allow_stale=True"):
        ctrl.compute(obs, ref)
    # Passed on on purpose (the runner's frozen estimate): the MPC holds its plan.
    command, stats = ctrl.compute(obs, ref, allow_stale=True)
    assert stats["status"] == "invalid_input" and stats["fallback"]
    # The next step, at a later time, solves; reset() starts the clock again.
    assert ctrl.compute(observe(plant.measure(), time_s=ctrl.period), ref)[1]["status"] == "solved"
    ctrl.reset(obs)
    assert ctrl.compute(obs, ref)[1]["status"] == "solved"
    # Controllers that do not read the time take the same observation again.
    osc = softmpc.make_controller("osc")
    osc_ref = np.tile(TARGET, (osc.preview_steps + 1, 1))
    osc.reset(obs)
    for _ in range(2):
        assert osc.compute(obs, osc_ref)[1]["status"] == "solved"


def test_the_bullet_plants_measurement_needs_an_estimator():
    plant = softmpc.make_plant({"type": "bullet"})
    m = plant.measure()
    assert m.q_true.size == 0
    # The documented snippet built an Observation from the empty q_true and compute() returned
    # invalid_input.
    with pytest.raises(ValueError, match=r"q is empty.*make_estimator\(\"default\"\)"):
        observe(m)
    ctrl = softmpc.make_controller("robust_mpc", {"horizon": 5})
    ref = np.tile(TARGET, (ctrl.preview_steps + 1, 1))
    truth = softmpc.make_estimator("truth")  # q_true, empty here
    truth.reset(m)
    with pytest.raises(ValueError, match=r"reset: observation.q has 0 values; robust_mpc's arm "
                                         r"has nq = 4 \(rad\).*make_estimator"):
        ctrl.reset(truth.update(m))
    est = softmpc.make_estimator("default")  # q from the frames
    est.reset(m)
    obs = est.update(m)
    ctrl.reset(obs)
    assert ctrl.compute(obs, ref)[1]["status"] == "solved"


def test_an_observation_the_controller_cannot_use_is_refused_naming_it():
    m = softmpc.make_plant({"type": "cvode"}).measure()
    ctrl = softmpc.make_controller("robust_mpc", {"horizon": 5})
    ref = np.tile(TARGET, (ctrl.preview_steps + 1, 1))
    ctrl.reset(observe(m))
    with pytest.raises(ValueError, match=r"compute: observation.q has 2 values; robust_mpc's arm "
                                         r"has nq = 4"):
        ctrl.compute(observe(m, q=np.zeros(2), dq=np.zeros(2)), ref)
    with pytest.raises(ValueError, match=r"observation.dq = \[0, nan, 0, 0\] is not finite"):
        ctrl.compute(observe(m, dq=np.array([0.0, np.nan, 0.0, 0.0])), ref)
    with pytest.raises(ValueError, match=r"observation.chamber_pressures has 5 values; "
                                         r"robust_mpc's arm has 6 chambers"):
        ctrl.compute(observe(m, chamber_pressures=np.zeros(5)), ref)
    bad = ref.copy()
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match=r"reference_preview\[2\] = \[0.05, nan, -0.27\]: tip "
                                         r"points must be finite"):
        ctrl.compute(observe(m), bad)
    with pytest.raises(ValueError, match=r"Observation: dq has 3 values, q 4"):
        observe(m, dq=np.zeros(3))
    # None of these counted as a step: the next observation at t = 0 is still the first.
    assert ctrl.compute(observe(m), ref)[1]["status"] == "solved"


def test_a_clamped_command_warns_naming_the_chamber_and_the_limit():
    plant = softmpc.make_plant({"type": "cvode"})
    assert plant.p_max == 65e3
    with pytest.warns(softmpc.ClampWarning) as record:
        # It returned "ok" and said nothing.
        assert plant.step(np.array([1e9, -5.0, 0.0, 0.0, 20e3, 0.0]), 0.05) == "ok"
    (w,) = record
    assert str(w.message) == ("plant.step: command clamped into [0, p_max = 65000 Pa] "
                              "(chamber 0: 1e+09 Pa -> 65000 Pa, chamber 1: -5 Pa -> 0 Pa)")
    assert w.filename == __file__  # the warning points at the caller's line
    assert issubclass(softmpc.ClampWarning, UserWarning)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert plant.step(np.array([65e3, 0.0, 0.0, 0.0, 20e3, 0.0]), 0.05) == "ok"  # in range
        # As an error the warning stops the step before it is taken.
        t = plant.time
        with pytest.raises(softmpc.ClampWarning):
            plant.step(np.full(6, 70e3), 0.05)
        assert plant.time == t


def test_a_non_finite_command_raises_and_the_plant_is_not_stepped():
    plant = softmpc.make_plant({"type": "cvode"})
    # It returned the string "command_rejected" (the previous command held).
    with pytest.raises(ValueError, match=r"pressures\[2\] = nan: chamber pressures must be "
                                         r"finite \(Pa\); the plant was not stepped"):
        plant.step(np.array([0.0, 0.0, np.nan, 0.0, 0.0, 0.0]), 0.05)
    with pytest.raises(ValueError, match=r"pressures\[5\] = inf"):
        plant.step(np.array([0.0, 0.0, 0.0, 0.0, 0.0, np.inf]), 0.05)
    with pytest.raises(ValueError, match=r"dt: must be > 0 \(s\), got -0.1"):
        plant.step(np.zeros(6), -0.1)
    assert plant.time == 0.0
