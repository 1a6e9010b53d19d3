"""Bad options raise Python exceptions with the command line's messages: the CLI prints
"softmpc: <message>" (configuration errors, exit 2) or "softmpc: error: <message>" (exit 1);
the Python exception's text is <message>."""
import numpy as np
import pytest

import softmpc
from conftest import cli, write_scenario


def cli_message(stderr):
    line = stderr.strip().splitlines()[-1]
    assert line.startswith("softmpc: ")
    line = line[len("softmpc: "):]
    return line[len("error: "):] if line.startswith("error: ") else line


def test_bad_controller_option_in_a_scenario(tmp_path, softmpc_bin):
    scenario = write_scenario(tmp_path / "bad.yaml",
                              controller={"type": "robust_mpc", "rate_hz": 15,
                                          "options": {"horizon": 7, "horizn": 3}})
    code, _, err = cli(softmpc_bin, "run", scenario, "--out", tmp_path / "cli", "--quiet")
    assert code == 2
    message = cli_message(err)
    assert "horizn" in message
    with pytest.raises(softmpc.ConfigError) as e:
        softmpc.run(scenario, out=tmp_path / "py")
    assert str(e.value) == message
    with pytest.raises(softmpc.ConfigError) as e:
        softmpc.components(scenario)
    assert str(e.value) == message
    # A ConfigError is a ValueError, for callers that catch bad input generally.
    assert issubclass(softmpc.ConfigError, ValueError)


def test_bad_scenario_value(tmp_path, softmpc_bin):
    scenario = write_scenario(tmp_path / "bad.yaml", duration_s=-1.0)
    code, _, err = cli(softmpc_bin, "run", scenario, "--out", tmp_path / "cli", "--quiet")
    assert code == 2
    with pytest.raises(softmpc.ConfigError) as e:
        softmpc.run(scenario, out=tmp_path / "py")
    assert str(e.value) == cli_message(err)


def test_bad_identify_option(tmp_path, softmpc_bin):
    args = dict(log=tmp_path / "missing.csv", fit="dynamics", out=tmp_path / "arm.yaml")
    # A value the command line's option check refuses: CLI11's message, as a ValueError.
    code, _, err = cli(softmpc_bin, "identify", "--log", args["log"], "--fit", "stiffness",
                       "--out", args["out"])
    assert code != 0
    with pytest.raises(ValueError) as e:
        softmpc.identify(**{**args, "fit": "stiffness"})
    assert str(e.value) and str(e.value) in err
    # A log that does not exist: the reader's message.
    code, _, err = cli(softmpc_bin, "identify", "--log", args["log"], "--fit", "dynamics",
                       "--out", args["out"])
    assert code == 1
    with pytest.raises(RuntimeError) as e:
        softmpc.identify(**args)
    assert str(e.value) == cli_message(err)


def test_bad_controller_and_plant_options():
    with pytest.raises(softmpc.ConfigError, match="horizn"):
        softmpc.make_controller("robust_mpc", {"horizn": 3})
    with pytest.raises(softmpc.ConfigError, match="unknown controller type|type"):
        softmpc.make_controller("no_such_mpc")
    with pytest.raises(softmpc.ConfigError, match="unknown plant type 'no_such_plant'"):
        softmpc.make_plant({"type": "no_such_plant"})
    plant = softmpc.make_plant({"type": "cvode"})
    with pytest.raises(ValueError, match="expected 6 chamber pressures"):
        plant.step(np.zeros(5), 0.01)


def test_nan_and_non_dicts_are_refused_naming_the_key_not_the_json_library():
    """They reached nlohmann's parser ("unexpected JSON content (parse error ...)") or dict()."""
    with pytest.raises(softmpc.ConfigError, match="'options.rtol': nan is not a finite number"):
        softmpc.make_plant({"type": "cvode", "options": {"rtol": float("nan")}})
    with pytest.raises(softmpc.ConfigError, match="'horizon': inf"):
        softmpc.make_controller("robust_mpc", {"horizon": np.inf})
    with pytest.raises(softmpc.ConfigError, match="'q_weights\\[1\\]': nan"):
        softmpc.make_controller("robust_mpc", {"q_weights": np.array([1.0, np.nan])})
    with pytest.raises(TypeError, match="make_plant: expected a dict or a YAML file, got int"):
        softmpc.make_plant(3)
    with pytest.raises(TypeError, match="make_controller: expected a dict or a YAML file, got list"):
        softmpc.make_controller("robust_mpc", [1])
    with pytest.raises(softmpc.ConfigError, match="'options': expected a mapping"):
        softmpc.make_plant({"type": "cvode", "options": 5})


def test_a_loaded_scenario_runs_as_its_dict(tmp_path):
    scenario = softmpc.load_scenario(write_scenario(tmp_path / "s.yaml", duration_s=0.4))
    run = softmpc.run(scenario)
    assert run["meta"]["scenario"]["name"] == "short_circle"
    assert len(run["log"]["time_s"]) == 6


def test_a_repeated_key_in_an_options_file_is_refused_naming_it(tmp_path):
    # Python reads files with the command line's one YAML loader: a key given twice (the second
    # silently winning) is a ConfigError at that key.
    options = tmp_path / "controller.yaml"
    options.write_text("horizon: 7\nperiod_s: 0.1\nhorizon: 9\n")
    with pytest.raises(softmpc.ConfigError, match="horizon"):
        softmpc.make_controller("robust_mpc", str(options))
    plant = tmp_path / "plant.yaml"
    plant.write_text("type: cvode\ntype: bullet\n")
    with pytest.raises(softmpc.ConfigError, match="type"):
        softmpc.make_plant(str(plant))
