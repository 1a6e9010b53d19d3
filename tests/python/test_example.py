"""examples/python/closed_loop.py runs, and its output shows what it claims: the MPC brings the
tip onto the circle, and the injected stiffness mismatch changes the result."""
import csv
import os
import subprocess
import sys

import numpy as np

EXAMPLE = os.path.join(os.path.dirname(__file__), "..", "..", "examples", "python",
                       "closed_loop.py")


def test_closed_loop_example(tmp_path):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    p = subprocess.run([sys.executable, EXAMPLE, "--out", str(tmp_path), "--duration", "3",
                        "--no-plot"], capture_output=True, text=True, env=env)
    assert p.returncode == 0, p.stderr
    with open(tmp_path / "closed_loop_tip_error.csv") as f:
        rows = list(csv.reader(f))
    header, data = rows[0], np.array(rows[1:], dtype=float)
    assert header[0] == "time_s" and len(header) == 3
    assert data.shape == (45, 3)
    t, matched, mismatched = data.T
    assert matched[0] > 50  # it starts straight, 10 cm off the circle
    assert np.all(matched[t > 2] < 5) and np.all(mismatched[t > 2] < 5)
    assert not np.array_equal(matched, mismatched)
