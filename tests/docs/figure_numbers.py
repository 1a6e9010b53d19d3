#!/usr/bin/python3
"""The documentation's numbers of the cheap figures, checked against a fresh run of them.

Runs `softmpc paper --only circle,square` (full length, about 2 minutes) once, then checks
- the README's numbers of the main job (figure circle), to the digit the README shows (within
  half a unit of its last digit): the worked example's table (tip RMSE of the three
  MPC-vs-baseline columns on the three plants), the ratios of the paper's claim, and the 50 Hz
  paragraph (the best MPC at 50 Hz and the lab's controllers);
- every table of the pages marked as coming from these figures (`<!-- doc-table -->`), with
  scripts/doc_tables.py check on the run's output.
A number that a change of the code moves fails here until the page says the new one
(`scripts/doc_tables.py update --out DIR` rewrites the marked tables from a paper output).

  figure_numbers.py --softmpc BIN --source SOURCE_DIR [--jobs N]
"""
import argparse
import collections
import csv
import os
import re
import subprocess
import sys
import tempfile

PLANTS = {"CVODE, ideal valves": "cvode_ideal_valves", "CVODE, arm-file valves": "cvode",
          "Bullet": "bullet"}
TABLE_COLUMNS = ["robust_mpc", "pressure_mpc", "quasi_static"]
PLANT_ORDER = ["cvode_ideal_valves", "cvode", "bullet"]
FIGURES = ["circle", "square"]


def tolerance(text):
    """Half a unit of the last digit a number is written with."""
    decimals = len(text.split(".")[1]) if "." in text else 0
    return 0.5 * 10.0 ** -decimals + 1e-9


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--softmpc", required=True)
    ap.add_argument("--source", required=True)
    ap.add_argument("--jobs", default="2")
    args = ap.parse_args()
    readme = open(os.path.join(args.source, "README.md"), encoding="utf-8").read()
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "paper")
        r = subprocess.run([args.softmpc, "paper", "--only", ",".join(FIGURES), "--out", out,
                            "--no-plots", "-q", "--jobs", args.jobs],
                           capture_output=True, text=True)
        if r.returncode not in (0, 3):
            sys.exit(f"softmpc paper exited {r.returncode}:\n{r.stdout}\n{r.stderr}")
        rmse = collections.defaultdict(list)
        with open(os.path.join(out, "paper_summary.csv")) as f:
            for row in csv.DictReader(f):
                if row["figure"] == "circle":
                    rmse[(row["plant"], row["controller"])].append(1e3 * float(row["rmse_m"]))
        tool = os.path.join(args.source, "scripts", "doc_tables.py")
        tables = subprocess.run([sys.executable, tool, "check", "--out", out, "--source",
                                 args.source], capture_output=True, text=True)
    mm = {k: sum(v) / len(v) for k, v in rmse.items()}
    failures, checked = [], 0

    def check(where, text, value):
        nonlocal checked
        checked += 1
        if abs(float(text) - value) > tolerance(text):
            failures.append(f"{where}: README says {text}, the run gives {value:.4g}")

    for label, plant in PLANTS.items():
        m = re.search(r"^\| " + re.escape(label) + r" \| ([\d.]+) mm \| ([\d.]+) mm \| ([\d.]+) mm \|$",
                      readme, re.M)
        if not m:
            failures.append(f"table row '{label}' not found in the README")
            continue
        for text, controller in zip(m.groups(), TABLE_COLUMNS):
            check(f"table, {label}, {controller}", text, mm[(plant, controller)])

    m = re.search(r"ratios ([\d.]+) and ([\d.]+) with ideal valves, ([\d.]+) and ([\d.]+) with the"
                  r"\s+arm file's, ([\d.]+)\s+and ([\d.]+) on Bullet", readme)
    if not m:
        failures.append("the claim's ratios sentence not found in the README")
    else:
        texts = iter(m.groups())
        for plant in PLANT_ORDER:
            for controller in ("robust_mpc", "pressure_mpc"):
                check(f"ratio {controller}/quasi_static on {plant}", next(texts),
                      mm[(plant, controller)] / mm[(plant, "quasi_static")])

    for label, controller in (("\\(pressure_mpc,", "pressure_mpc_50hz"), ("osc at 80 Hz", "osc"),
                              ("inverse_dynamics", "inverse_dynamics")):
        m = re.search(label + r"\s+([\d.]+)\s+/\s+([\d.]+)\s+/\s+([\d.]+) mm", readme)
        if not m:
            failures.append(f"the 50 Hz paragraph's numbers of {controller} not found")
            continue
        for text, plant in zip(m.groups(), PLANT_ORDER):
            check(f"50 Hz paragraph, {controller} on {plant}", text, mm[(plant, controller)])

    for f in failures:
        print("FAIL:", f)
    print(f"README: {checked - len([f for f in failures if 'README says' in f])} passed, "
          f"{len(failures)} failed")
    print("marked tables (scripts/doc_tables.py check):")
    print(tables.stdout + tables.stderr, end="")
    sys.exit(1 if failures or tables.returncode != 0 else 0)


if __name__ == "__main__":
    main()
