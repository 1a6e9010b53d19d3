"""softmpc from Python: the arm model, plants, controllers, runs and suites (docs/python.md).

Every function goes through the C++ code the `softmpc` command line uses, so the numbers and
the error messages are the command line's. Units are SI (m, rad, s, Pa, N·m). Arrays in and
out are numpy float64 arrays. Configuration errors raise softmpc.ConfigError (a ValueError)
with the message the command line prints after "softmpc: "; other bad input raises ValueError,
failures RuntimeError. help(softmpc.<name>) documents each call; docs/python.md has the table.

Resources named as "config/..." are found as the command line finds them: the path itself,
then under $SOFTMPC_DATA_DIR, then the resources this package was built or installed with.
"""
import os as _os
import sys as _sys
import tempfile as _tempfile
import time as _time
import types as _types
import json as _jsonlib

from . import _paths
from ._paths import DATA_DIR

_os.environ.setdefault("SOFTMPC_DATA_DIR", DATA_DIR)


def _numpy_missing(error):
    """The ImportError to raise when numpy cannot be imported: which interpreter this is, the
    one softmpc was built for, and the package that provides numpy there."""
    here = _sys.executable or "this interpreter"
    built_for = getattr(_paths, "PYTHON", "/usr/bin/python3")
    same = bool(_sys.executable) and _os.path.realpath(_sys.executable) == \
        _os.path.realpath(built_for)
    message = f"softmpc needs numpy, which {here} cannot import ({error}). "
    if same:
        message += ("Install Debian's python3-numpy (sudo apt-get install python3-numpy), "
                    "the numpy softmpc was built against.")
    else:
        message += (f"softmpc was built for {built_for}: run it with {built_for}, which has "
                    "numpy once Debian's python3-numpy is installed (sudo apt-get install "
                    "python3-numpy). A python3 on PATH (pyenv, a venv) may not see Debian's "
                    "packages.")
    cls = ModuleNotFoundError if isinstance(error, ModuleNotFoundError) else ImportError
    return cls(message, name="numpy")


try:
    import numpy as _np
except ImportError as _error:
    raise _numpy_missing(_error) from _error

from ._softmpc import (  # noqa: E402
    ArmModel,
    ClampWarning,
    ConfigError,
    Controller,
    Estimator,
    Measurement,
    Observation,
    Plant,
    PlantState,
    Scenario,
    __version__,
    controller_types,
)
from . import _softmpc  # noqa: E402

for _cls in (ArmModel, ClampWarning, ConfigError, Controller, Estimator, Measurement,
             Observation, Plant, PlantState, Scenario):
    _cls.__module__ = "softmpc"  # where users import them from
del _cls

__all__ = [
    "ArmModel", "ClampWarning", "ConfigError", "Controller", "DATA_DIR", "Estimator",
    "Measurement", "Observation", "Plant", "PlantState", "RunResult", "Scenario", "SuiteResult",
    "components", "controller_types", "identify", "load_scenario", "make_controller",
    "make_estimator", "make_plant", "preview", "read_run", "run", "suite",
]

_DEFAULT_ARM = "config/arms/sopra.yaml"


def _is_path(x):
    return isinstance(x, (str, _os.PathLike))


def _mapping(x, what):
    """x as a dict, or TypeError naming what it should have been."""
    if isinstance(x, dict) or (hasattr(x, "keys") and hasattr(x, "__getitem__")):
        return dict(x)
    if isinstance(x, Scenario):  # load_scenario()'s result runs as its dict
        return x.to_dict()
    raise TypeError(f"{what}: expected a dict or a YAML file, got {type(x).__name__}")


def _json(doc, what="options"):
    """A dict (numpy arrays and scalars allowed) as JSON text for the C++ side. A NaN or an
    infinity (JSON has neither) raises ConfigError naming its key."""
    def check(o, path):
        if isinstance(o, dict):
            for k, v in o.items():
                check(v, f"{path}.{k}" if path else str(k))
        elif isinstance(o, (list, tuple, _np.ndarray)):
            for i, v in enumerate(o):
                check(v, f"{path}[{i}]")
        elif isinstance(o, (float, _np.floating)) and not _np.isfinite(o):
            raise ConfigError(f"{what}: '{path}': {o} is not a finite number")

    def default(o):
        if isinstance(o, _np.ndarray):
            return o.tolist()
        if isinstance(o, _np.generic):
            return o.item()
        raise TypeError(f"cannot pass {type(o).__name__} to softmpc")
    check(doc, "")
    return _jsonlib.dumps(doc, default=default, allow_nan=False)


def make_plant(spec):
    """A simulated arm, a Plant.

    spec: a YAML file or a dict with the keys type (cvode | bullet), arm (an arm file, default
    config/arms/sopra.yaml), options (as a scenario's plant.options: mismatch, sensor, valves,
    tolerances), obstacles ([{centre_m, radius_m}] in m, bullet) and seed (an int, the sensor
    noise). The plant starts at rest at q = 0 with zero chamber pressures. Raises ConfigError on
    an unknown key or a bad value, TypeError on a spec that is neither a file nor a dict.
    """
    if _is_path(spec):
        return _softmpc._make_plant(_os.fspath(spec), True)
    return _softmpc._make_plant(_json(_mapping(spec, "make_plant"), "plant"), False)


def make_controller(type, options=None, arm=_DEFAULT_ARM):
    """A controller, a Controller.

    type: one of controller_types() (robust_mpc, osc, ...); options: a dict, a YAML file, or
    None for the defaults (config/controllers/<type>.yaml; units in the key names: period_s in
    s, pressures in Pa); arm: the controller's model, an ArmModel or an arm file. Raises
    ConfigError on an unknown type, an unknown key or a bad value.
    """
    model = arm if isinstance(arm, ArmModel) else ArmModel.load(_os.fspath(arm))
    if options is None:
        return _softmpc._make_controller(type, "", False, model)
    if _is_path(options):
        return _softmpc._make_controller(type, _os.fspath(options), True, model)
    return _softmpc._make_controller(
        type, _json(_mapping(options, "make_controller"), "controller options"), False, model)


def make_estimator(type="default", options=None, arm=_DEFAULT_ARM):
    """The state estimator of a scenario's `estimator` section, an Estimator.

    type: "default" (the plants' StateEstimator: q from the measured frames; options as
    config/plants/estimator.yaml) or "truth" (the measurement's q_true, cvode only); options: a
    dict or None; arm: an ArmModel or an arm file. Use estimator.reset(m), then
    estimator.update(m) -> Observation, with Measurement(frames, chamber_pressures, time_s) of
    your motion capture. Raises ConfigError on an unknown type or option.
    """
    model = arm if isinstance(arm, ArmModel) else ArmModel.load(_os.fspath(arm))
    return _softmpc._make_estimator(
        type, "" if options is None else _json(_mapping(options, "make_estimator"), "estimator options"),
        model)


def _scenario_file(scenario, directory):
    """A scenario given as a file or a dict, as a file (a dict is written to `directory`)."""
    if _is_path(scenario):
        return _os.fspath(scenario)
    doc = _mapping(scenario, "scenario")
    name = doc.get("name", "scenario")
    path = _os.path.join(directory, f"{name}.yaml")
    with open(path, "w") as f:  # JSON is YAML
        f.write(_json(doc, "scenario"))
    return path


def load_scenario(scenario, seed=None):
    """The validated scenario, a Scenario.

    scenario: a file or a dict of the scenario schema (experiments/scenario.h); seed: an int to
    run it with instead of its own. Raises ConfigError naming the file, key and why.
    """
    with _tempfile.TemporaryDirectory() as tmp:
        return Scenario.load(_scenario_file(scenario, tmp), seed)


def preview(scenario, t, horizon):
    """The tip reference r(t + j·T), j = 0 … horizon, of `scenario` (a Scenario, T its control
    period) at time t (s), as a
    (horizon + 1) × 3 array (m). A controller reads controller.preview_steps of them (an MPC's
    horizon; 2 for osc and inverse_dynamics, for the reference's velocity and acceleration)."""
    T = scenario.control_period_s
    return _np.array([scenario.reference(t + j * T) for j in range(horizon + 1)])


def components(scenario, seed=None):
    """The components `softmpc run` builds for a scenario (a Scenario, a file or a dict).

    Returns a namespace: plant (a Plant, reset to the initial state), controller, estimator,
    initial_state (a PlantState), initial_command (chamber pressures held before the first
    command, Pa), p_max_pa (Pa) and scenario. seed: an int instead of the scenario's. Raises
    ConfigError on a bad scenario.
    """
    s = scenario if isinstance(scenario, Scenario) else load_scenario(scenario, seed)
    c = _softmpc._components(s)
    out = _types.SimpleNamespace(
        plant=c.take_plant(), controller=c.take_controller(), estimator=c.take_estimator(),
        initial_state=c.initial_state, initial_command=_np.array(c.initial_command),
        p_max_pa=c.p_max_pa, scenario=s)
    out.plant.reset(out.initial_state)
    return out


class RunResult(dict):
    """A run directory read by read_run() (and returned by run()): the dict {"log": {column:
    array}, "meta": meta.json, "metrics": metrics.json, "dir": the directory}, plus "summary"
    from run(); its repr shows the scenario, controller, steps, tip RMSE and plant status."""

    def __repr__(self):
        meta, metrics = self.get("meta", {}), self.get("metrics", {})
        scenario = meta.get("scenario", {})
        name = scenario.get("name") if isinstance(scenario, dict) else scenario
        rmse = metrics.get("rmse_m")
        fields = [f"dir={self.get('dir')!r}", f"scenario={name!r}",
                  f"controller={meta.get('controller')!r}",
                  f"steps={len(self.get('log', {}).get('time_s', ()))}",
                  f"rmse_mm={1e3 * rmse:.4g}" if isinstance(rmse, (int, float)) else "rmse_mm=None",
                  f"plant_status={meta.get('plant_status')!r}"]
        return f"RunResult({', '.join(fields)})"


class SuiteResult(dict):
    """What suite() returns: the dict of the suite's summary (total, completed, skipped, failed,
    plant_failures, plant_failure_runs, reported) and "runs", the run directories under
    OUT/runs; its repr shows the counts."""

    def __repr__(self):
        keys = ("total", "completed", "skipped", "failed", "plant_failures", "reported")
        fields = [f"{k}={self.get(k)!r}" for k in keys]
        fields.append(f"runs=[{len(self.get('runs', ()))} run directories]")
        return f"SuiteResult({', '.join(fields)})"


def _single_run_dir(out):
    runs = _os.path.join(out, "runs")
    dirs = sorted(_os.listdir(runs)) if _os.path.isdir(runs) else []
    if len(dirs) != 1:
        raise RuntimeError(f"{out}: expected one run in runs/, found {len(dirs)}")
    return _os.path.join(runs, dirs[0])


def _raise_failed(out, summary):
    failed = _os.path.join(out, "failed")
    reasons = []
    if _os.path.isdir(failed):
        for name in sorted(_os.listdir(failed)):
            with open(_os.path.join(failed, name)) as f:
                reasons.append(f"run {name[:-4]} failed: {f.read().strip()}")
    raise RuntimeError("; ".join(reasons) or f"{summary['failed']} run(s) failed")


class _ProgressLine:
    """The default progress of run() and suite() on a terminal: one line on stderr, rewritten
    in place (at most 10 times a second), ended when the steps are done or the call ends."""

    def __init__(self, what, stream):
        self._what, self._stream = what, stream
        self._start = _time.monotonic()
        self._open = False

    @staticmethod
    def _clock(seconds):
        m, s = divmod(int(round(seconds)), 60)
        return f"{m // 60}:{m % 60:02d}:{s:02d}" if m >= 60 else f"{m}:{s:02d}"

    def __call__(self, done, total):
        frac = done / total if total > 0 else 1.0
        width = 24
        filled = int(frac * width)
        elapsed = _time.monotonic() - self._start
        eta = self._clock(elapsed * (total - done) / done) if 0 < done < total else "0:00"
        line = (f"\rsoftmpc {self._what} [{'#' * filled}{'.' * (width - filled)}] "
                f"{100 * frac:3.0f}% {done}/{total} steps, {self._clock(elapsed)} elapsed, "
                f"ETA {eta} ")
        self._stream.write(line)
        self._open = done < total
        if not self._open:
            self._stream.write("\n")
        self._stream.flush()

    def close(self):
        if self._open:
            self._stream.write("\n")
            self._stream.flush()
            self._open = False


def _progress(progress, what):
    """progress= of run() and suite() as (callback or None, the line to close or None)."""
    if progress is None:
        stream = _sys.stderr
        try:
            tty = stream is not None and stream.isatty()
        except (AttributeError, ValueError):  # no isatty, or a closed stream
            tty = False
        progress = tty
    if progress is True:
        line = _ProgressLine(what, _sys.stderr)
        return line, line
    if progress is False:
        return None, None
    if callable(progress):
        return progress, None
    raise TypeError("progress: expected None (a progress line on a terminal), True, False or a "
                    f"callable progress(done, total), got {type(progress).__name__}")


def _with_progress(progress, what, call):
    callback, line = _progress(progress, what)
    try:
        return call(callback)
    finally:
        if line is not None:
            line.close()


def run(scenario, out=None, seed=None, force=False, plots=False, quiet=True, allow_large=False,
        progress=None):
    """`softmpc run SCENARIO --out OUT`: one closed-loop run.

    scenario: a file, a dict or a Scenario; out: the output directory (None: a temporary one,
    removed after reading); seed: an int instead of the scenario's; force: replace an existing
    OUT; plots: write the report's figures; quiet: False prints the command line's messages
    (work limits, per-run lines) on stderr; allow_large: run beyond the work limits; progress:
    None prints one progress line on stderr when it is a terminal, True always, False never, or
    a callable progress(done, total) called with the control steps done and to do (increasing,
    at most 10 times a second, last with (total, total)); an exception it raises stops the run
    as Ctrl-C does and is raised. Returns a RunResult (read_run() of the run, plus "summary").
    Raises ConfigError on a bad scenario, RuntimeError with the runner's message when the run
    fails, KeyboardInterrupt at Ctrl-C (at the next control step).
    """
    with _tempfile.TemporaryDirectory() as tmp:
        target = _os.fspath(out) if out is not None else _os.path.join(tmp, "out")
        summary = _with_progress(progress, "run", lambda callback: _softmpc._run(
            _scenario_file(scenario, tmp), target, seed, force, quiet, plots, allow_large,
            callback))
        if summary["failed"] > 0:
            _raise_failed(target, summary)
        result = read_run(_single_run_dir(target))
        result["summary"] = summary
        return result


def suite(suite, out, jobs=1, shard="1/1", force=False, resume=False, report=True, plots=False,
          quiet=True, allow_large=False, progress=None):
    """`softmpc suite SUITE --out OUT --jobs JOBS …`: the runs of a suite file.

    suite: the suite file; out: the output directory; jobs: runs at once (worker processes);
    shard: "k/n", this process's slice; force: replace an existing OUT; resume: keep OUT's
    finished runs and run the rest; report: write the report; plots: its figures; quiet,
    allow_large, progress: as for run() (progress counts the control steps of all runs of the
    shard). Returns a SuiteResult: the summary (total, completed, skipped, failed,
    plant_failures, plant_failure_runs, reported) and "runs", the run directories under
    OUT/runs. Raises ConfigError on a bad suite, ValueError on bad options, RuntimeError on an
    output directory it may not write, KeyboardInterrupt at Ctrl-C.
    """
    summary = _with_progress(progress, "suite", lambda callback: _softmpc._suite(
        _os.fspath(suite), _os.fspath(out), jobs, shard, force, resume, quiet, report, plots,
        allow_large, callback))
    runs = _os.path.join(_os.fspath(out), "runs")
    summary["runs"] = sorted(_os.path.join(runs, d) for d in _os.listdir(runs)) \
        if _os.path.isdir(runs) else []
    return SuiteResult(summary)


def read_run(run_dir):
    """A run directory (OUT/runs/<id>) as a RunResult: {"log": {column: array}, "meta":
    meta.json, "metrics": metrics.json, "dir": run_dir}. The columns are log.csv's
    (experiments/run_log.h: time_s in s, positions in m, q in rad, pressures in Pa), read by the
    harness's own parser; "status" is a list of strings, every other column a float array.
    Raises RuntimeError on a log that does not follow the schema."""
    run_dir = _os.fspath(run_dir)
    log = _softmpc._read_log(_os.path.join(run_dir, "log.csv"))
    log = {k: (v if k == "status" else _np.asarray(v)) for k, v in log.items()}
    out = RunResult(log=log, dir=run_dir)
    for name in ("meta", "metrics"):
        path = _os.path.join(run_dir, f"{name}.json")
        with open(path) as f:
            out[name] = _jsonlib.load(f)
    return out


def identify(log, fit, out, **options):
    """`softmpc identify --log LOG… --fit FIT --out OUT [--option value …]`: the command itself.

    log: a log file or a list of them; fit: what to fit (dynamics, pressure, ...); out: the
    arm file to write; options: a keyword per option of the command (validate=[…],
    holdout="last-step", fix_stiffness=True, window=2.0, …; underscores for dashes; True for a
    flag). The report prints on standard output as the command's does. Returns {"arm": OUT,
    "model": ArmModel}. Raises ValueError on an option the command refuses, RuntimeError on a
    failed fit or an unreadable log.
    """
    args = []
    for f in ([log] if _is_path(log) else list(log)):
        args += ["--log", _os.fspath(f)]
    args += ["--fit", fit, "--out", _os.fspath(out)]
    for key, value in options.items():
        flag = "--" + key.replace("_", "-")
        if value is True:
            args.append(flag)
        elif value is False or value is None:
            continue
        elif isinstance(value, (list, tuple)):
            for v in value:
                args += [flag, _os.fspath(v) if _is_path(v) else str(v)]
        else:
            args += [flag, _os.fspath(value) if _is_path(value) else str(value)]
    code = _softmpc._identify(args)
    if code != 0:
        raise RuntimeError(f"identify: exit status {code}")
    return {"arm": _os.fspath(out), "model": ArmModel.load(_os.fspath(out))}
