#!/usr/bin/python3
"""The docs test's runner on fixture pages (tests/docs/fixtures): it runs every ```sh/```bash
command in the checkout's layout with the wrapped softmpc, honours skip markers, refuses a
misspelt one and a bare `softmpc` (the pages call build/bin/softmpc; none is on PATH), fails
naming the file and line of each command that does not run, and runs a page in a clean clone's
layout whatever the checkout holds besides (out/, results/, shards/, an untracked page).

  runner_test.py SOURCE_DIR BUILD_DIR
"""
import os
import shutil
import subprocess
import sys
import tempfile

here = os.path.dirname(os.path.abspath(__file__))
source, build = sys.argv[1], sys.argv[2]
runner = os.path.join(here, "doc_commands.py")


def run(fixture, checkout=None):
    page_source = fixture if os.path.isabs(fixture) else os.path.join(here, "fixtures", fixture)
    p = subprocess.run([sys.executable, runner, "--source", page_source,
                        "--checkout", checkout or source, "--build", build, "--timeout", "120"],
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    return p.returncode, p.stdout.decode()


failed = []


def check(cond, what, out):
    if not cond:
        failed.append(f"{what}\n--- output ---\n{out}")


rc, out = run("pass")
check(rc == 0, "pass: expected exit 0", out)
check("README.md:4: ok" in out and "README.md:12: ok" in out, "pass: README commands run", out)
check("README.md:20: skipped block (it fails on purpose)" in out, "pass: skip marker", out)
check(os.path.join("docs", "page.md") + ":4: ok" in out, "pass: docs/*.md read", out)
check(os.path.join("sub", "README.md") + ":4: ok" in out, "pass: folder README read", out)
check("not: a shell block" not in out, "pass: a yaml block is not run", out)

rc, out = run("fail")
check(rc == 1, f"fail: expected exit 1, got {rc}", out)
check("README.md:5: exit" in out and "softmpc no-such-command" in out,
      "fail: names the file and line of the failing command", out)
check("README.md:10: exit" in out, "fail: every failing command is named", out)
check("README.md:6: ok" in out, "fail: the block goes on after a failure", out)
check("README.md:16: exit 127" in out and "softmpc: command not found" in out,
      "fail: softmpc is not on PATH (it was: the runner put build/bin there)", out)
check("3 documented command(s) do not run" in out, "fail: counts the failures", out)

rc, out = run("bad_marker")
check(rc == 1 and "README.md:3: unknown docs-test marker" in out,
      "bad_marker: a misspelt marker is an error naming its line", out)

rc, out = run("bare")
check(rc == 1 and "README.md:6: a bare `softmpc`: write build/bin/softmpc" in out,
      "bare: a bare softmpc, in a skipped block too, is an error naming its line", out)


def git(repo, *args):
    subprocess.run(["git", "-C", repo, *args], check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)


# A checkout holding what following the pages (or a user) leaves: the pages run as in a clean
# clone, and a page git does not track is not read. It linked shards/ and results/ into the
# scratch directory (the sharding example then refused its existing --out shards/1) and read
# every README.md on disk.
clone = tempfile.mkdtemp(prefix="softmpc-docs-clone-")
try:
    os.symlink(os.path.join(source, "config"), os.path.join(clone, "config"))
    with open(os.path.join(clone, "README.md"), "w") as f:
        f.write("# A clean clone\n\n```sh\n"
                "test ! -e shards && test ! -e results && test ! -e side.gif && test ! -e stray\n"
                "seq 1 2 | xargs -I{} build/bin/softmpc suite config/suites/demo_seeds.yaml "
                "--out shards/{} --shard {}/12 --quiet --no-report\n"
                "build/bin/softmpc run config/scenarios/circle.yaml --out out/c --quiet "
                "--no-plots\n```\n")
    git(clone, "init", "-q")
    git(clone, "add", "README.md", "config")
    for d in ("out/c", "results/circle", "shards/1", "stray"):
        os.makedirs(os.path.join(clone, d))
        open(os.path.join(clone, d, "left.txt"), "w").write("left behind\n")
    open(os.path.join(clone, "side.gif"), "w").write("GIF89a")
    with open(os.path.join(clone, "stray", "README.md"), "w") as f:
        f.write("# Not tracked\n\n```sh\nfalse\n```\n")
    rc, out = run(clone, checkout=clone)
    check(rc == 0, f"clean clone: expected exit 0, got {rc}", out)
    check("README.md:4: ok" in out and "README.md:6: ok" in out, "clean clone: the page ran", out)
    check("stray/README.md" not in out, "clean clone: an untracked page is not read", out)
finally:
    shutil.rmtree(clone, ignore_errors=True)

if failed:
    print("\n\n".join(failed))
    sys.exit(1)
print("docs runner: all cases pass")
