"""run() and suite() report progress: progress(done, total) with the control steps done, in the
calling thread, increasing and ending at the total; by default one line on stderr when it is a
terminal and nothing otherwise; an exception the callback raises stops the call."""
import json
import os
import pty
import subprocess
import sys
import time

import pytest

import softmpc
from conftest import write_scenario


def recorder():
    calls = []

    def progress(done, total):
        calls.append((done, total))
    return calls, progress


def assert_counts_up_to(calls, total):
    assert calls and calls[-1] == (total, total), calls
    assert all(t == total for _, t in calls), calls
    dones = [d for d, _ in calls]
    assert dones == sorted(set(dones)) and dones[0] > 0, calls  # strictly increasing


def test_run_reports_its_control_steps(tmp_path):
    scenario = write_scenario(tmp_path / "s.yaml", duration_s=3.0)  # 45 steps
    calls, progress = recorder()
    start = time.monotonic()
    result = softmpc.run(scenario, progress=progress)
    assert_counts_up_to(calls, 45)
    if time.monotonic() - start > 0.5:  # polled every 0.1 s: a longer run is seen on its way
        assert len(calls) >= 2, calls
    assert len(result["log"]["time_s"]) == 45


def test_suite_reports_the_steps_of_all_its_runs_and_a_resume_starts_done(tmp_path):
    scenario = write_scenario(tmp_path / "s.yaml", duration_s=1.0)  # 15 steps a run
    suite = tmp_path / "suite.yaml"
    suite.write_text(json.dumps({"name": "three", "scenarios": [str(scenario)],
                                 "seeds": [1, 2, 3]}))
    calls, progress = recorder()
    summary = softmpc.suite(suite, tmp_path / "out", jobs=2, report=False, progress=progress)
    assert summary["completed"] == 3
    assert_counts_up_to(calls, 45)
    # Resumed with every run finished: nothing to do, done at once.
    calls, progress = recorder()
    summary = softmpc.suite(suite, tmp_path / "out", resume=True, report=False, progress=progress)
    assert summary["skipped"] == 3 and calls == [(45, 45)]


def test_an_exception_in_the_callback_stops_the_run_and_is_raised(tmp_path):
    scenario = write_scenario(tmp_path / "s.yaml", duration_s=3.0)

    def progress(done, total):
        raise ZeroDivisionError(f"stop at {done}/{total}")
    with pytest.raises(ZeroDivisionError, match="stop at"):
        softmpc.run(scenario, out=tmp_path / "out", progress=progress)
    # The stop it requested is over: the next run runs.
    calls, progress = recorder()
    softmpc.run(scenario, out=tmp_path / "again", progress=progress)
    assert_counts_up_to(calls, 45)


def test_a_bad_progress_is_refused(tmp_path):
    with pytest.raises(TypeError, match="progress: expected None"):
        softmpc.run(write_scenario(tmp_path / "s.yaml"), progress=5)


SCRIPT = "import sys, softmpc; softmpc.run(sys.argv[1]); print('finished', flush=True)"


def test_default_progress_is_a_line_on_a_terminal_and_silent_otherwise(tmp_path):
    scenario = str(write_scenario(tmp_path / "s.yaml", duration_s=1.0))
    # stderr a pipe: nothing (the default is quiet).
    p = subprocess.run([sys.executable, "-c", SCRIPT, scenario], capture_output=True, text=True)
    assert p.returncode == 0 and p.stdout == "finished\n" and p.stderr == "", p.stderr
    # stderr a terminal: one line, rewritten in place, ended with the run.
    master, slave = pty.openpty()
    p = subprocess.Popen([sys.executable, "-c", SCRIPT, scenario], stdin=subprocess.DEVNULL,
                         stdout=subprocess.PIPE, stderr=slave)
    os.close(slave)
    text = b""
    while True:
        try:
            chunk = os.read(master, 4096)
        except OSError:  # EIO: the other end closed
            break
        if not chunk:
            break
        text += chunk
    os.close(master)
    assert p.wait() == 0 and p.stdout.read() == b"finished\n"
    line = text.decode()
    assert line.startswith("\rsoftmpc run [") and "15/15 steps" in line, line
    assert line.endswith("\r\n") and line.count("\n") == 1, line  # the tty's \n is \r\n
