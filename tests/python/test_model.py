"""ArmModel.at() is `softmpc model --json`: the same keys and bit-identical numbers (both print
or pass doubles exactly: the CLI's JSON writes 17 significant digits, and the inputs are given as
Python's round-trip repr), at random states, with and without the pressure states."""
import json

import numpy as np
import pytest

import softmpc
from conftest import cli

ARM = "config/arms/sopra.yaml"


def as_arrays(value):
    if isinstance(value, list) and value and isinstance(value[0], dict):
        return [as_arrays(v) for v in value]
    if isinstance(value, dict):
        return {k: as_arrays(v) for k, v in value.items()}
    if isinstance(value, list):
        return np.array(value, dtype=float)
    return value


def assert_same(py, ref, where=""):
    if isinstance(ref, dict):
        assert set(py) == set(ref), where
        for k in ref:
            assert_same(py[k], ref[k], f"{where}.{k}")
    elif isinstance(ref, list):
        assert len(py) == len(ref), where
        for i, (a, b) in enumerate(zip(py, ref)):
            assert_same(a, b, f"{where}[{i}]")
    elif isinstance(ref, np.ndarray):
        a = np.asarray(py)
        assert a.shape == ref.shape, where
        assert np.array_equal(a, ref), f"{where}: max |diff| {np.max(np.abs(a - ref))}"
    else:
        assert py == ref, where


@pytest.mark.parametrize("pressure_states", [False, True])
def test_model_matches_cli_at_random_states(softmpc_bin, pressure_states):
    model = softmpc.ArmModel.load(ARM)
    rng = np.random.default_rng(15 + pressure_states)
    for _ in range(3):
        q = rng.uniform(-1.5, 1.5, model.nq)
        dq = rng.uniform(-2.0, 2.0, model.nq)
        ts = float(rng.uniform(0.01, 0.2))
        args = ["model", "--arm", ARM, "--q", ",".join(map(repr, q)),
                "--dq", ",".join(map(repr, dq)), "--ts", repr(ts), "--json"]
        if pressure_states:
            args.append("--pressure-states")
        code, out, err = cli(softmpc_bin, *args)
        assert code == 0, err
        ref = as_arrays(json.loads(out))
        py = model.at(q, dq, ts=ts, pressure_states=pressure_states)
        assert_same(py, ref)
        # Not a tautology of two zero arrays: the state moves the tip off the straight arm.
        assert np.linalg.norm(py["tip"][:2]) > 1e-3
        assert py["Ad"].shape[0] > 2 * model.nq if pressure_states else py["Ad"].shape[0] == 2 * model.nq


def test_model_rejects_a_state_of_the_wrong_size():
    model = softmpc.ArmModel.load(ARM)
    with pytest.raises(ValueError, match=f"q: expected {model.nq} values"):
        model.at(np.zeros(model.nq + 1))
    with pytest.raises(ValueError, match="ts: must be > 0"):
        model.at(np.zeros(model.nq), ts=-1.0)


def test_model_rejects_an_absurd_state():
    """1e308 rad overflowed the kinematics into a NaN tip that was returned as an answer."""
    model = softmpc.ArmModel.load(ARM)
    q = np.zeros(model.nq)
    q[0] = 1e308
    with pytest.raises(ValueError, match="q: entry 0 is 1e\\+308 rad"):
        model.at(q)
    with pytest.raises(ValueError, match="dq: entry 1"):
        model.at(np.zeros(model.nq), np.array([0.0, 2e4] + [0.0] * (model.nq - 2)))


def test_defaults_are_the_commands(softmpc_bin):
    """dq and ts left out (None) mean what leaving out --dq and --ts means."""
    model = softmpc.ArmModel.load(ARM)
    q = np.linspace(-0.4, 0.5, model.nq)
    code, out, err = cli(softmpc_bin, "model", "--arm", ARM, "--q", ",".join(map(repr, q)),
                         "--json")
    assert code == 0, err
    assert_same(model.at(q), as_arrays(json.loads(out)))
    assert_same(model.at(q, None, None), as_arrays(json.loads(out)))
