#!/usr/bin/python3
"""Command-line cases of more than one step (tests/app/CMakeLists.txt registers each as
app.<case>): per-run overrides in the run directory, --plant on a run and a suite, --resume on
run, which config file a relative path finds, --version's revision, identify's input checks,
list's descriptions, animate's scratch files, Ctrl-C on a suite.

  cli_cases.py CASE SOFTMPC SOURCE_DIR BUILD_DIR
"""
import json
import glob
import os
import re
import shutil
import subprocess
import sys
import tempfile

CASE, SOFTMPC, SOURCE, BUILD = sys.argv[1:5]
CIRCLE = os.path.join(SOURCE, "config", "scenarios", "circle.yaml")


class Failure(Exception):
    pass


def softmpc(*args, ok=True, cwd=None, env=None):
    p = subprocess.run([SOFTMPC, *args], cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       env=None if env is None else {**os.environ, **env})
    out, err = p.stdout.decode(), p.stderr.decode()
    if ok is not None and (p.returncode == 0) != ok:
        raise Failure(f"softmpc {' '.join(args)}: exit {p.returncode}, expected "
                      f"{'0' if ok else 'non-zero'}\nstdout:\n{out}\nstderr:\n{err}")
    return out, err


def expect(cond, what, *context):
    if not cond:
        raise Failure(what + "".join(f"\n--- {c}" for c in context))


def only_meta(out_dir):
    metas = glob.glob(os.path.join(out_dir, "runs", "*", "meta.json"))
    expect(len(metas) == 1, f"expected one run in {out_dir}, got {metas}")
    return json.load(open(metas[0]))


def case_overrides_in_meta(tmp):
    out = os.path.join(tmp, "o")
    softmpc("run", CIRCLE, "--out", out, "-q", "--no-plots", "--set",
            "controller.options.horizon=15", "--set", "reference.period_s=5", "--duration", "2")
    sc = only_meta(out)["scenario"]
    expect(sc["controller"]["options"]["horizon"] == 15, "horizon not 15", sc)
    expect(sc["reference"]["period_s"] == 5, "period_s not 5", sc)
    expect(sc["duration_s"] == 2, "duration_s not 2", sc)
    # A flow value, and the last --duration counts.
    out2 = os.path.join(tmp, "o2")
    softmpc("run", CIRCLE, "--out", out2, "-q", "--no-plots", "--duration", "3", "--set",
            "reference.centre_m=[0.01, 0, -0.25]", "--set", "delay={model: fixed, fixed_s: 0.01}",
            "--duration", "1.5")
    sc = only_meta(out2)["scenario"]
    expect(sc["reference"]["centre_m"] == [0.01, 0, -0.25], "centre_m", sc)
    expect(sc["delay"] == {"model": "fixed", "fixed_s": 0.01}, "delay", sc)
    expect(sc["duration_s"] == 1.5, "the last --duration", sc)


def case_plant_override(tmp):
    out = os.path.join(tmp, "o")
    softmpc("run", CIRCLE, "--out", out, "-q", "--no-plots", "--plant", "bullet",
            "--duration", "1.5")
    sc = only_meta(out)["scenario"]
    expect(sc["plant"]["type"] == "bullet" and sc["plant"]["name"] == "bullet", "type", sc)
    expect(sc["plant"]["options"].get("links_per_segment") == 8,
           "the shipped config/plants/bullet.yaml options", sc["plant"])
    expect(sc["plant"]["step_s"] == 0.01, "circle.yaml's step_s kept", sc["plant"])
    # In a suite, --plant replaces the suite's plants; --set applies after its controllers.
    suite = os.path.join(tmp, "s.yaml")
    with open(suite, "w") as f:
        f.write(f"scenarios: [{CIRCLE}]\n"
                "controllers: [{type: robust_mpc, options: {horizon: 5}}]\n"
                "plants: [cvode, {type: cvode, name: other}]\n")
    out = os.path.join(tmp, "suite")
    softmpc("suite", suite, "--out", out, "-q", "--no-report", "--plant", "bullet", "--set",
            "controller.options.horizon=9", "--duration", "1.5")
    runs = sorted(os.listdir(os.path.join(out, "runs")))
    expect(runs == ["circle__robust_mpc__bullet__s1"], f"runs {runs}")
    sc = only_meta(out)["scenario"]
    expect(sc["controller"]["options"]["horizon"] == 9, "--set after the suite's controllers", sc)
    # An unknown key inside the options is named as written.
    _, err = softmpc("suite", suite, "--out", os.path.join(tmp, "never"), "-q", "--set",
                     "controller.options.horizn=9", ok=False)
    expect("--set controller.options.horizn=9 (on " in err and "horizn" in err, "named", err)
    expect(not os.path.exists(os.path.join(tmp, "never")), "nothing written")


def case_run_resume(tmp):
    out = os.path.join(tmp, "o")
    args = ["run", CIRCLE, "--out", out, "-q", "--no-plots", "--duration", "1.5"]
    softmpc(*args)
    _, err = softmpc(*args, ok=False)
    expect("--resume" in err, "the refusal suggests --resume", err)
    out2, err = softmpc("run", CIRCLE, "--out", out, "--no-plots", "--duration", "1.5",
                        "--resume")
    expect("had finished" in err, "--resume reports the finished run", err)
    # Another scenario (here: another duration) is not the interrupted run; the refusal speaks of
    # the run and its scenario (it said "... and the suite now": there is no suite).
    _, err = softmpc("run", CIRCLE, "--out", out, "-q", "--no-plots", "--duration", "1.6",
                     "--resume", ok=False)
    expect("circle__" in err, "names the run that differs", err)
    expect(err.startswith(f"softmpc: error: cannot resume '{out}': its run circle__") and
           "another scenario than this command's" in err and "--duration" in err and
           "--force" in err, "says why, as a run, and what to do", err)
    expect("suite" not in err.replace("suite.json", ""), "no suite in a run's refusal", err)


def write_user_scenario(path, arm):
    text = open(CIRCLE).read()
    text, n = re.subn(r"(?m)^arm: .*$", f"arm: {arm}", text)
    assert n == 1
    with open(path, "w") as f:
        f.write(text)


def case_config_fallback(tmp):
    # A user's file whose relative arm path is neither in the working directory nor next to it:
    # the installed one is used, and the note says which.
    mine = os.path.join(tmp, "mine.yaml")
    write_user_scenario(mine, "config/arms/sopra.yaml")
    _, err = softmpc("run", mine, "--out", os.path.join(tmp, "o"), "-q", "--no-plots",
                     "--duration", "1.5", cwd=tmp)
    installed = os.path.join(BUILD, "share", "softmpc", "config", "arms", "sopra.yaml")
    note = [l for l in err.splitlines() if "note:" in l]
    expect(len(note) == 1, "exactly one note", err)
    expect(f"{mine} names 'config/arms/sopra.yaml'" in note[0] and
           os.path.join(tmp, "config", "arms", "sopra.yaml") in note[0] and
           installed in note[0], "the note names the file, both places and the file used", err)
    # Next to the user's file: used, no note.
    os.makedirs(os.path.join(tmp, "arms"))
    shutil.copy(os.path.join(SOURCE, "config", "arms", "sopra.yaml"), os.path.join(tmp, "arms"))
    mine2 = os.path.join(tmp, "mine2.yaml")
    write_user_scenario(mine2, "arms/sopra.yaml")
    _, err = softmpc("run", mine2, "--out", os.path.join(tmp, "o2"), "-q", "--no-plots",
                     "--duration", "1.5", cwd="/")
    expect("note:" not in err, "no note for a sibling", err)
    expect(only_meta(os.path.join(tmp, "o2"))["scenario"]["arm"] ==
           os.path.join(tmp, "arms", "sopra.yaml"), "the sibling is used")
    # A shipped scenario naming shipped files: no note.
    _, err = softmpc("run", "config/scenarios/circle.yaml", "--out", os.path.join(tmp, "o3"),
                     "-q", "--no-plots", "--duration", "1.5", cwd=tmp)
    expect("note:" not in err, "no note for a shipped file", err)
    # Nowhere: refused, naming the places looked at.
    mine3 = os.path.join(tmp, "mine3.yaml")
    write_user_scenario(mine3, "config/arms/nope.yaml")
    _, err = softmpc("run", mine3, "--out", os.path.join(tmp, "o4"), "-q", ok=False, cwd=tmp)
    expect("'arm': arm file 'config/arms/nope.yaml' not found" in err and
           os.path.join(tmp, "config", "arms", "nope.yaml") in err and "installed" in err,
           "the refusal names where it looked", err)


def case_version_revision(tmp):
    out, _ = softmpc("--version")
    header = os.path.join(BUILD, "experiments", "generated", "experiments", "git_revision.h")
    m = re.search(r'SOFTMPC_GIT_REVISION "([^"]*)"', open(header).read())
    expect(m, f"no revision in {header}")
    cmake = open(os.path.join(SOURCE, "CMakeLists.txt")).read()
    version = re.search(r"project\(softmpc VERSION ([0-9.]+)", cmake).group(1)
    want = f"softmpc {version}" + ("" if m.group(1) == "unknown" else f" (git {m.group(1)})")
    expect(out.strip() == want, f"--version printed '{out.strip()}', expected '{want}'")


def case_identify_checks_inputs(tmp):
    log = os.path.join(SOURCE, "data", "sopra", "valve_step_log.csv")
    fit = os.path.join(tmp, "fit.yaml")
    _, err = softmpc("identify", "--log", log, "--fit", "pressure", "--out", fit, "--validate",
                     os.path.join(tmp, "held_out.csv"), ok=False)
    expect("held_out.csv" in err, "names the missing --validate file", err)
    expect(not os.path.exists(fit), "nothing fitted or written before the inputs are checked")
    _, err = softmpc("identify", "--log", log, "--fit", "pressure", "--out",
                     os.path.join(tmp, "no", "dir", "fit.yaml"), ok=False)
    expect("does not exist" in err, "an --out in a missing directory", err)


def run_exit(*args):
    p = subprocess.run([SOFTMPC, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    return p.returncode, p.stdout.decode(), p.stderr.decode()


def case_report_honest(tmp):
    """report on a damaged run: a 1e308 tip is refused naming the line and column (it reported
    NaN metrics and exit 0); a log cut to one row is an incomplete run, exit 3 as for run/suite."""
    out = os.path.join(tmp, "r")
    softmpc("run", CIRCLE, "--out", out, "-q", "--no-plots", "--duration", "2")
    rc, _, err = run_exit("report", out, "--no-plots")
    expect(rc == 0, f"report on a whole run: exit {rc}", err)
    log = glob.glob(os.path.join(out, "runs", "*", "log.csv"))[0]
    lines = open(log).read().splitlines(True)
    header = lines[0].rstrip("\n").split(",")
    col = header.index("tip_x_m")
    huge = os.path.join(tmp, "huge")
    shutil.copytree(out, huge)
    row = lines[25].rstrip("\n").split(",")
    row[col] = "1e308"
    bad = lines[:25] + [",".join(row) + "\n"] + lines[26:]
    open(glob.glob(os.path.join(huge, "runs", "*", "log.csv"))[0], "w").write("".join(bad))
    rc, _, err = run_exit("report", huge, "--no-plots")
    expect(rc not in (0, 3), f"1e308 tip: exit {rc}", err)
    expect("log.csv:26: column tip_x_m" in err and "not a position" in err,
           "names the line and column of the 1e308 tip", err)
    short = os.path.join(tmp, "short")
    shutil.copytree(out, short)
    open(glob.glob(os.path.join(short, "runs", "*", "log.csv"))[0], "w").write(
        "".join(lines[:2]))
    rc, _, err = run_exit("report", short, "--no-plots")
    expect(rc == 3, f"one-row log: exit {rc}, expected 3", err)
    expect("ended early: 1 of" in err, "says the run ended early", err)


def case_animate_leaves_no_scratch(tmp):
    """animate writes the GIF and the strip and nothing else into the directory it writes them
    to (it left side.dat, side_marks.dat, side_tip.dat, side_strip.dat, side_strip_marks.dat,
    side_scene.dat, side.gp and side.gp.log in the user's working directory); its gnuplot scratch
    files live in a temporary directory that is gone afterwards. --no-render writes just those."""
    out = os.path.join(tmp, "o")
    softmpc("run", CIRCLE, "--out", out, "-q", "--no-plots", "--duration", "1.5")
    work, scratch = os.path.join(tmp, "work"), os.path.join(tmp, "scratch")
    os.makedirs(work)
    os.makedirs(scratch)
    stdout, _ = softmpc("animate", out, "--view", "xz", "--out", "side.gif", "--frames", "3",
                        cwd=work, env={"TMPDIR": scratch})
    expect(sorted(os.listdir(work)) == ["side.gif", "side_strip.png"],
           f"the working directory holds {sorted(os.listdir(work))}", stdout)
    expect(open(os.path.join(work, "side.gif"), "rb").read(6) == b"GIF89a", "a GIF")
    expect(os.listdir(scratch) == [], f"scratch files left in $TMPDIR: {os.listdir(scratch)}")
    before = set(os.listdir(out))
    softmpc("animate", out, "--frames", "3", env={"TMPDIR": scratch})  # into the run directory
    expect(set(os.listdir(out)) - before == {"arm_3d.gif", "arm_3d_strip.png"},
           f"added to {out}: {sorted(set(os.listdir(out)) - before)}")
    expect(os.listdir(scratch) == [], f"scratch files left in $TMPDIR: {os.listdir(scratch)}")
    raw = os.path.join(tmp, "raw")
    os.makedirs(raw)
    stdout, _ = softmpc("animate", out, "--out", "side.gif", "--no-render", cwd=raw)
    expect("side.gp" in os.listdir(raw) and "side.dat" in os.listdir(raw) and
           "side.gif" not in os.listdir(raw), f"--no-render wrote {sorted(os.listdir(raw))}", stdout)


def case_suite_interrupt(tmp):
    """Ctrl-C on a suite (SIGINT to its process group, as a terminal sends it) ends it with exit
    status 130 (it died of the signal), keeps the finished runs, leaves no runs/.tmp-* behind (it
    left runs/.tmp-errors) and no failed/ run, and prints the command that continues it; that
    command finishes the suite."""
    import shlex
    import signal
    out = os.path.join(tmp, "s")
    suite = os.path.join(SOURCE, "config", "suites", "demo_seeds.yaml")
    p = subprocess.Popen([SOFTMPC, "suite", suite, "--out", out, "--jobs", "2", "--duration", "6",
                          "--no-plots"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         start_new_session=True)
    first = p.stderr.readline().decode()
    expect("[1/12]" in first, "the suite started", first)
    os.killpg(p.pid, signal.SIGINT)
    _, rest = p.communicate(timeout=120)
    err = first + rest.decode()
    expect(p.returncode == 130, f"exit status {p.returncode}, expected 130", err)
    left = [os.path.join(r, n) for r, dirs, files in os.walk(out) for n in dirs + files
            if n.startswith(".tmp")]
    expect(not left, f"left behind: {left}", err)
    expect(not os.path.exists(os.path.join(out, "failed")), "an interrupted run counted failed", err)
    kept = [d for d in os.listdir(os.path.join(out, "runs"))]
    m = re.search(r"softmpc: interrupted: (\d+) of 12 runs finished and are kept in " +
                  re.escape(out) + r"; continue with:\n  (.*)\n", err)
    expect(m, "says what was kept and how to continue", err)
    expect(int(m.group(1)) == len(kept) and len(kept) < 12, f"{m.group(1)} kept, runs/: {kept}", err)
    command = shlex.split(m.group(2))
    expect(command[0] == SOFTMPC and command[-1] == "--resume", "the command as typed, --resume",
           m.group(2))
    resumed = subprocess.run(command + ["-q"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    expect(resumed.returncode == 0, f"the continuation exits {resumed.returncode}",
           resumed.stderr.decode())
    expect(len(os.listdir(os.path.join(out, "runs"))) == 12, "the suite is complete")


def leading_comment(path):
    """A YAML file's leading comment as one line (what `softmpc list` describes it by)."""
    text = []
    for line in open(path, encoding="utf-8").read().split("\n"):
        if not line.strip():
            if text:
                break
            continue
        if not line.startswith("#"):
            break
        part = line.lstrip("#").strip()
        if part:
            text.append(part)
    return " ".join(text)


def without_asides(text):
    out, depth = "", 0
    for c in text:
        if c == "(":
            if depth == 0:
                out = out.rstrip(" ")
            depth += 1
        elif c == ")" and depth:
            depth -= 1
        elif not depth:
            out += c
    return out


def case_list_descriptions_whole(tmp):
    """`softmpc list` describes each shipped file by a whole sentence of its leading comment (it
    cut the first comment line mid-sentence with '…'), wrapped, and never by the header every
    file has (quasi_static.yaml's read 'Quasi-static baseline (no dynamics). SI units. Every key
    is optional; the in-class defaults …')."""
    out, _ = softmpc("list", cwd=SOURCE)
    rows, current = [], None
    for line in out.split("\n"):
        m = re.match(r"^  (\S+)  +(\S.*)$", line)
        if m:
            current = [m.group(1), m.group(2)]
            rows.append(current)
        elif current and re.match(r"^ {6,}\S", line):
            current[1] += " " + line.strip()
        else:
            current = None
    files = [r for r in rows if r[0].startswith("config/")]
    shipped = sorted(os.path.relpath(f, SOURCE) for kind in
                     ("scenarios", "suites", "controllers", "plants", "arms")
                     for f in glob.glob(os.path.join(SOURCE, "config", kind, "*.yaml")))
    expect(sorted(r[0] for r in files) == shipped, "every shipped file listed once",
           [r[0] for r in files], shipped)
    header = ("SI units", "Every key", "every key is optional", "values below are the defaults",
              "in-class defaults")
    for name, what in rows:
        expect("…" not in what and not what.endswith(":"), f"{name}: cut ('{what}')")
        expect(not any(h in what for h in header), f"{name}: the YAML header ('{what}')")
    for name, what in files:
        expect(what.endswith("."), f"{name}: not a whole sentence ('{what}')")
        comment = leading_comment(os.path.join(SOURCE, name))
        whole = False
        for text in (comment, without_asides(comment)):
            starts = [0] + [m.end() for m in re.finditer(r"[.;] ", text)]
            whole = whole or any(text[s:].startswith(what[:-1]) and
                                 text[s + len(what) - 1:s + len(what)] in (".", ";", "!", "?")
                                 for s in starts)
        expect(whole, f"{name}: '{what}' is not a sentence of its comment", comment)


def main():
    case = globals().get("case_" + CASE)
    if not case:
        print(f"unknown case {CASE}")
        return 2
    tmp = tempfile.mkdtemp(prefix=f"softmpc-{CASE}-")
    try:
        case(tmp)
    except Failure as e:
        print(f"app.{CASE}: {e}")
        return 1
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"app.{CASE}: ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
