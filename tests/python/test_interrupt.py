"""Ctrl-C during run() and suite() raises KeyboardInterrupt between control steps, as a Python
user expects (it was held until the whole run had ended; the command line stops at once)."""
import glob
import json
import os
import signal
import subprocess
import sys
import textwrap

import pytest

from conftest import write_scenario

SCRIPT = textwrap.dedent("""
    import json, sys
    import softmpc
    what, scenario, out = sys.argv[1:4]
    print("started", flush=True)
    try:
        if what == "run":
            softmpc.run(scenario, out=out)
        else:
            softmpc.suite(scenario, out, jobs=2)
    except KeyboardInterrupt:
        print("KeyboardInterrupt", flush=True)
        sys.exit(130)
    print("finished", flush=True)
""")


def interrupt(what, target, out, tmp_path):
    script = tmp_path / "interrupt_me.py"
    script.write_text(SCRIPT)
    p = subprocess.Popen([sys.executable, str(script), what, str(target), str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "started"
    # The run's own start (scenario checks, the output directory) comes first: wait for it.
    for _ in range(2000):
        if os.path.isdir(os.path.join(out, "runs")) or p.poll() is not None:
            break
        try:
            p.wait(timeout=0.01)
        except subprocess.TimeoutExpired:
            pass
    p.send_signal(signal.SIGINT)
    # 9000 control steps each (minutes of work): only a prompt stop ends within the timeout.
    stdout, stderr = p.communicate(timeout=120)
    return p.returncode, stdout, stderr


@pytest.mark.parametrize("what", ["run", "suite"])
def test_ctrl_c_stops_between_control_steps(tmp_path, what):
    scenario = write_scenario(tmp_path / "long_circle.yaml", duration_s=600.0)
    target = scenario
    if what == "suite":
        target = tmp_path / "two_long.yaml"
        target.write_text(json.dumps({"name": "two_long", "scenarios": [str(scenario)],
                                      "seeds": [1, 2]}))
    out = tmp_path / "out"
    code, stdout, stderr = interrupt(what, target, out, tmp_path)
    assert code == 130 and "KeyboardInterrupt" in stdout, (code, stdout, stderr)
    assert "finished" not in stdout
    # No run was completed: the stop came between steps, not after the runs.
    assert not glob.glob(os.path.join(out, "runs", "*", "meta.json"))
