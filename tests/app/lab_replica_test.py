#!/usr/bin/env python3
"""The replica of the lab's MPC (config/suites/paper_sim_to_real.yaml's lab_mpc) fed the held-out
real logs row by row (softmpc replay-controller): it must drive its two segments alike, as the
lab's controller did (logged 0.98-1.00), with every chamber's command correlated with the logged
one; on the three 15 Hz runs, with the rate limit the lab ran them with (8 mbar a step), its commands
must be the logged ones to within 30 % of their RMS. And the form read before (the prediction's
actuation as the arm's, the rate limit on every step, the box on ceil(N/4) steps), or the 15 Hz runs
at 20 mbar a step, must not, or this test tells nothing."""
import re
import subprocess
import sys

SOFTMPC, SUITE = sys.argv[1], sys.argv[2]
OLD_FORM = ["--set", "controller.options.model_actuation_scale=1",
            "--set", "controller.options.constraints.rate_steps=all",
            "--set", "controller.options.constraints.pressure_steps=quarter",
            "--set", "controller.options.constraints.du_max_pa=2000"]


def rows(extra):
    out = subprocess.run([SOFTMPC, "replay-controller", SUITE, "--controller", "lab_mpc", *extra],
                         capture_output=True, text=True, check=True).stdout
    table = {}
    for line in out.splitlines():
        m = re.match(r"\| (replay_mpc_\w+) \| lab_mpc \|(.*)\|$", line)
        if not m:
            continue
        cells = [c.strip() for c in m.group(2).split("|")]
        numbers = lambda c: [float(x) for x in c.split()]
        table[m.group(1)] = {"correlation": numbers(cells[4]), "alike_logged": numbers(cells[5]),
                             "alike_replica": numbers(cells[6]),
                             "rms_ratio": float(cells[2]) / float(cells[3])}
    assert len(table) == 4, out
    return table


failures = []
for log, r in rows([]).items():
    if min(r["alike_logged"]) < 0.95:
        failures.append(f"{log}: the log itself is not driven alike: {r['alike_logged']}")
    if min(r["alike_replica"]) < 0.95:
        failures.append(f"{log}: replica's segments alike {r['alike_replica']} (< 0.95)")
    if min(r["correlation"]) < 0.45:
        failures.append(f"{log}: a chamber's correlation with the logged command {r['correlation']} (< 0.45)")
SLOW = ["replay_mpc_fast2", "replay_mpc_hor73", "replay_mpc_longtime2"]
for log, r in rows([]).items():
    if log in SLOW and (r["rms_ratio"] > 0.3 or min(r["correlation"]) < 0.9):
        failures.append(f"{log}: replica − logged is {r['rms_ratio']:.2f} of the logged RMS"
                        f" (> 0.3) or a chamber's correlation {r['correlation']} < 0.9")
for log, r in rows(["--set", "controller.options.constraints.du_max_pa=2000"]).items():
    if log in SLOW and r["rms_ratio"] < 0.5:
        failures.append(f"{log}: at 20 mbar a step the replica is as close ({r['rms_ratio']:.2f}):"
                        " the rate-limit check does not discriminate")
for log, r in rows(OLD_FORM).items():
    if min(r["alike_replica"]) > 0.5:
        failures.append(f"{log}: the old form drives the segments alike too ({r['alike_replica']}):"
                        " the check does not discriminate")
if failures:
    print("\n".join(failures))
    sys.exit(1)
print("lab replica: segments driven alike on the four held-out logs, the 15 Hz runs' commands within 30 % of the logged RMS; the old form and 20 mbar a step do not")
