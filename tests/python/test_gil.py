"""The GIL is released while softmpc works: another Python thread keeps running during a run
and during controller solves. The ticking thread sleeps 1 ms between ticks and needs the GIL
for each; were it held for the whole call, no tick would fall well inside the call (at most
one switch interval, 5 ms, at either end)."""
import threading
import time

import numpy as np

import softmpc
from conftest import write_scenario


class Ticker:
    def __init__(self):
        self.ticks, self._stop = [], threading.Event()
        self._thread = threading.Thread(target=self._run)

    def _run(self):
        while not self._stop.is_set():
            self.ticks.append(time.monotonic())
            time.sleep(0.001)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()

    def inside(self, t0, t1, margin=0.05):
        return sum(t0 + margin < t < t1 - margin for t in self.ticks)


def test_another_thread_runs_during_a_run(tmp_path):
    # A run long enough to tell (a faster machine gets a longer one).
    for duration_s in (2.0, 8.0, 32.0):
        scenario = write_scenario(tmp_path / f"circle_{duration_s:g}.yaml", duration_s=duration_s)
        with Ticker() as ticker:
            t0 = time.monotonic()
            result = softmpc.run(scenario, out=tmp_path / f"out_{duration_s:g}")
            t1 = time.monotonic()
        if t1 - t0 > 0.3:
            break
    assert len(result["log"]["time_s"]) == round(duration_s * 15)
    assert t1 - t0 > 0.3, "the run was too short to tell"
    assert ticker.inside(t0, t1) >= 10


def test_two_threads_solve_at_once(tmp_path):
    """Two controllers (the structured back-end, which may run concurrently) solve in two
    threads at once, the GIL released in each solve; both give the commands they give alone
    (no state shared between controllers)."""
    c = softmpc.components(write_scenario(tmp_path / "s.yaml"))
    m = c.plant.measure()
    c.estimator.reset(m)
    obs = c.estimator.update(m)
    ref = softmpc.preview(c.scenario, 0.0, c.controller.preview_steps)

    def solve(controller, out, n=60):
        controller.reset(obs)
        for k in range(n):  # the same state at the times of successive steps
            now = softmpc.Observation(q=obs.q, dq=obs.dq, chamber_pressures=obs.chamber_pressures,
                                      tip=obs.tip, time_s=k * controller.period)
            command, stats = controller.compute(now, ref)
            assert stats["status"] in ("solved", "acceptable")
            out.append(command["chamber_pressures"])

    alone = []
    solve(softmpc.components(write_scenario(tmp_path / "a.yaml")).controller, alone)
    outs = [[], []]
    ctrls = [softmpc.components(write_scenario(tmp_path / f"{i}.yaml")).controller
             for i in range(2)]
    assert ctrls[0].solver != "ipopt"
    threads = [threading.Thread(target=solve, args=(ctrls[i], outs[i])) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for out in outs:
        assert len(out) == len(alone)
        assert all(np.array_equal(a, b) for a, b in zip(out, alone))
    # The same state each step: the command still moves (rate limits, warm start).
    assert not np.array_equal(alone[0], alone[-1])
