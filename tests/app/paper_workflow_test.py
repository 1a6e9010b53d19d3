#!/usr/bin/python3
"""`softmpc paper` and `softmpc report` on figure directories, as a user meets them:

- a shortened run (--duration) says so beside its PASS/FAIL (stdout, paper.md);
- `softmpc report` on a figure directory keeps the figure's claims in its summary.html;
- a figure run alone (--only) into an output that holds another figure keeps that figure in
  paper.md and paper_summary.csv (read from its directory, marked as not run by this command).

  paper_workflow_test.py SOFTMPC
"""
import csv
import os
import subprocess
import sys
import tempfile


def softmpc(*args):
    r = subprocess.run([SOFTMPC, *args], capture_output=True, text=True, timeout=600)
    if r.returncode not in (0, 3):
        sys.exit(f"softmpc {' '.join(args)} exited {r.returncode}:\n{r.stdout}\n{r.stderr}")
    return r.stdout


def check(condition, what):
    if not condition:
        sys.exit("FAIL: " + what)
    print("ok:", what)


SOFTMPC = sys.argv[1]
with tempfile.TemporaryDirectory() as tmp:
    out = os.path.join(tmp, "paper")
    stdout = softmpc("paper", "--only", "faults", "--duration", "2", "--out", out, "--no-plots",
                     "-q", "--jobs", "2")
    check("Runs shortened to 2 s (--duration)" in stdout, "a shortened paper says so on stdout")
    with open(os.path.join(out, "paper.md")) as f:
        check("Runs shortened to 2 s (--duration)" in f.read(), "and in paper.md")

    page = os.path.join(out, "faults", "summary.html")
    with open(page) as f:
        claims = [line for line in f if "faults" in line and ("PASS" in line or "FAIL" in line)]
    check(claims, "the figure's page lists its claims after `softmpc paper`")
    stdout = softmpc("report", os.path.join(out, "faults"), "--no-plots")
    with open(page) as f:
        again = [line for line in f if "faults" in line and ("PASS" in line or "FAIL" in line)]
    check(again == claims, "and still after `softmpc report` on the figure's directory")
    check("Claims of the figure faults" in stdout, "report prints the figure's claims")

    softmpc("paper", "--only", "circle", "--duration", "2", "--out", out, "--no-plots", "-q",
            "--jobs", "2")
    with open(os.path.join(out, "paper.md")) as f:
        md = f.read()
    check("# Figure: circle" in md and "# Figure: faults" in md,
          "paper --only circle keeps the faults figure already in the output")
    check(md.index("# Figure: circle") < md.index("# Figure: faults"), "in the figures' order")
    check("Not run by this command" in md.split("# Figure: faults")[1],
          "and marks it as read from its directory")
    with open(os.path.join(out, "paper_summary.csv")) as f:
        figures = {row["figure"] for row in csv.DictReader(f)}
    check(figures == {"circle", "faults"}, f"paper_summary.csv has both figures ({figures})")
print("1 passed, 0 failed")
