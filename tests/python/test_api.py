"""What help(), repr() and dir() show a new user: a docstring on every public class, method,
property and function (naming each argument), reprs with the key fields, __version__ from the
project's version, a namespace with only the public API, and a missing numpy that says which
interpreter and package."""
import inspect
import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest

import softmpc
import softmpc.bridge
from conftest import cli, write_scenario

SOURCE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
SIGNATURE = re.compile(r"^\s*(\d+\.\s*)?[A-Za-z_]\w*\(.*\)(\s*->\s*.*)?$")  # pybind11's first lines


def public_callables():
    """(name, object) of every public function, class and class member of softmpc and
    softmpc.bridge, constructors included."""
    modules = [(softmpc, softmpc.__all__),
               (softmpc.bridge, [n for n, v in vars(softmpc.bridge).items()
                                 if not n.startswith("_") and callable(v)
                                 and getattr(v, "__module__", None) == "softmpc.bridge"])]
    for module, names in modules:
        for name in names:
            obj = getattr(module, name)
            qual = f"{module.__name__}.{name}"
            if not (callable(obj) or isinstance(obj, type)):
                continue  # DATA_DIR
            yield qual, obj
            if isinstance(obj, type) and not issubclass(obj, BaseException):
                for attr in vars(obj):
                    if attr.startswith("_") and attr != "__init__":
                        continue
                    member = getattr(obj, attr)
                    if attr == "__init__" and (member.__doc__ or "").startswith("Initialize self"):
                        continue  # a compiled class without a constructor (ArmModel.load makes one)
                    if attr == "__init__" and not getattr(member, "__doc__", None):
                        member = Documented(member, obj.__doc__)  # Python: the class says
                    yield f"{qual}.{attr}", member


class Documented:
    """A Python class's __init__ with its class's docstring, which documents it."""

    def __init__(self, function, doc):
        self.function, self.__doc__ = function, doc

    def __call__(self, *args, **kwargs):
        return self.function(*args, **kwargs)


def doc_text(obj):
    """The docstring without pybind11's signature lines."""
    doc = getattr(obj, "__doc__", None) or ""
    return "\n".join(line for line in doc.splitlines()
                     if line.strip() and not SIGNATURE.match(line)
                     and line.strip() != "Overloaded function.")


def split_top_level(text):
    """text split at the commas outside brackets (pybind11 types: ndarray[float64[m, 1]])."""
    parts, depth, start = [], 0, 0
    for i, c in enumerate(text):
        depth += {"[": 1, "(": 1, "]": -1, ")": -1}.get(c, 0)
        if c == "," and depth == 0:
            parts.append(text[start:i])
            start = i + 1
    return parts + [text[start:]] if text.strip() else parts


def parameters(obj):
    """The argument names of a function or method (pybind11's from its signature line)."""
    target = obj.fget if isinstance(obj, property) else obj
    target = target.function if isinstance(target, Documented) else target
    try:
        names = list(inspect.signature(target).parameters)
    except (TypeError, ValueError):
        first = (getattr(target, "__doc__", None) or "").splitlines()[:1]
        m = re.match(r"^\w+\((.*)\)", first[0]) if first else None
        names = [a.split(":")[0].strip() for a in split_top_level(m.group(1))] if m else []
    return [n.lstrip("*") for n in names if n.lstrip("*") not in ("self", "args", "kwargs", "")]


def test_every_public_callable_has_a_docstring_naming_its_arguments():
    seen, missing, unnamed = [], [], []
    for name, obj in public_callables():
        seen.append(name)
        text = doc_text(obj)
        if len(text) < 15:
            missing.append(name)
            continue
        if isinstance(obj, property) or isinstance(obj, type):
            continue
        for arg in parameters(obj):
            if arg not in ("options", "truth") and not re.search(rf"\b{arg}\b", text):
                unnamed.append(f"{name}: {arg}")
    assert "softmpc.Controller.compute" in seen and "softmpc.Plant.step" in seen
    assert "softmpc.ArmModel.p_max" in seen and "softmpc.Observation.__init__" in seen
    assert "softmpc.bridge.PlantBridge.publish_measurement" in seen
    assert not missing, f"no docstring: {missing}"
    assert not unnamed, f"arguments the docstring does not name: {unnamed}"


def test_docstrings_give_units():
    assert "(Pa" in doc_text(softmpc.Plant.step) and "(s" in doc_text(softmpc.Plant.step)
    assert "(m" in doc_text(softmpc.Controller.compute)
    assert "rad" in doc_text(softmpc.Observation.__init__)
    assert "Pa" in doc_text(softmpc.ArmModel.p_max)
    assert "(s)" in doc_text(softmpc.Controller.period)


def test_reprs_show_the_key_fields(tmp_path):
    arm = softmpc.ArmModel.load("config/arms/sopra.yaml")
    r = repr(arm)
    assert r.startswith("ArmModel('sopra'") and "nq=4" in r and "num_chambers=6" in r
    assert "p_max=65000 Pa" in r and arm.path in r

    plant = softmpc.make_plant({"type": "cvode"})
    plant.step(np.full(6, 10e3), 0.05)
    assert repr(plant) == "Plant('cvode', time=0.05 s, num_segments=2, p_max=65000 Pa)"
    r = repr(plant.state())
    assert r.startswith("PlantState(plant='cvode', time_s=0.05, ") and r.endswith(" values)")
    m = plant.measure()
    r = repr(m)
    assert r.startswith("Measurement(time_s=0.05, tip=[") and "chamber_pressures=[" in r
    assert "3 frames" in r and "q_true=[" in r

    obs = softmpc.Observation(q=[0.1, 0.0, 0.0, 0.0], chamber_pressures=np.zeros(6),
                              time_s=0.2)
    assert repr(obs) == ("Observation(time_s=0.2, q=[0.1, 0, 0, 0] rad, dq=[0, 0, 0, 0] rad/s, "
                         "chamber_pressures=[0, 0, 0, 0, 0, 0] Pa, tip=[nan, nan, nan] m)")

    ctrl = softmpc.make_controller("robust_mpc", {"horizon": 5})
    r = repr(ctrl)
    assert r.startswith("Controller('robust_mpc', solver=") and "horizon=5" in r
    assert "period=0.0666667 s" in r and "preview_steps=5" in r
    assert repr(softmpc.make_estimator()) == "Estimator('state_estimator')"

    scenario = softmpc.load_scenario(write_scenario(tmp_path / "s.yaml", duration_s=0.4))
    r = repr(scenario)
    assert r.startswith("Scenario('short_circle', controller='robust_mpc', plant='cvode'")
    assert "control_steps=6" in r and "seed=" in r

    result = softmpc.run(scenario, out=tmp_path / "out")
    r = repr(result)
    assert r.startswith("RunResult(dir=") and "scenario='short_circle'" in r and "steps=6" in r
    assert f"rmse_mm={1e3 * result['metrics']['rmse_m']:.4g}" in r and "plant_status='ok'" in r
    assert isinstance(result, dict) and result["log"]["time_s"].shape == (6,)  # still the dict

    suite = tmp_path / "suite.yaml"
    suite.write_text(json.dumps({"name": "two", "scenarios": [str(tmp_path / "s.yaml")],
                                 "seeds": [1, 2]}))
    summary = softmpc.suite(suite, tmp_path / "suite", jobs=2, report=False)
    assert repr(summary) == ("SuiteResult(total=2, completed=2, skipped=0, failed=0, "
                             "plant_failures=0, reported=False, runs=[2 run directories])")
    assert summary["total"] == 2 and len(summary["runs"]) == 2

    for obj in (arm, plant, m, obs, ctrl, scenario, result, summary):
        assert " object at 0x" not in repr(obj)


def test_version_is_the_projects(softmpc_bin):
    with open(os.path.join(SOURCE, "CMakeLists.txt")) as f:
        version = re.search(r"project\(softmpc\s+VERSION\s+([0-9.]+)", f.read()).group(1)
    assert softmpc.__version__ == version
    code, out, _ = cli(softmpc_bin, "--version")
    assert code == 0 and out.split()[1] == softmpc.__version__


def test_the_namespace_is_the_public_api():
    names = set(dir(softmpc))
    assert not names & {"np", "os", "json", "tempfile", "types", "sys", "time", "Components"}
    public = {n for n in names if not n.startswith("_")}
    assert public <= set(softmpc.__all__) | {"bridge"}, public - set(softmpc.__all__)
    assert all(hasattr(softmpc, n) for n in softmpc.__all__)
    assert "run" in softmpc.__all__ and "ClampWarning" in softmpc.__all__


BLOCK_NUMPY = "import sys; sys.modules['numpy'] = None; {before}import softmpc"


@pytest.mark.parametrize("executable", [None, "/opt/elsewhere/bin/python3"])
def test_a_missing_numpy_names_the_interpreter_and_the_package(executable):
    before = "" if executable is None else f"sys.executable = {executable!r}; "
    p = subprocess.run([sys.executable, "-c", BLOCK_NUMPY.format(before=before)],
                       capture_output=True, text=True)
    assert p.returncode != 0
    last = p.stderr.strip().splitlines()[-1]
    assert last.startswith("ModuleNotFoundError: softmpc needs numpy"), p.stderr
    assert "python3-numpy" in last and "apt-get install python3-numpy" in last
    assert (executable or sys.executable) in last
    if executable is not None:  # another interpreter: the one softmpc was built for is named
        assert f"softmpc was built for {sys.executable}: run it with {sys.executable}" in last
