#!/usr/bin/python3
"""The docs test's runner on fixture pages (tests/docs/fixtures): it runs every ```sh/```bash
command in the checkout's layout with the wrapped softmpc, honours skip markers, refuses a
misspelt one, and fails naming the file and line of each command that does not run.

  runner_test.py SOURCE_DIR BUILD_DIR
"""
import os
import subprocess
import sys

here = os.path.dirname(os.path.abspath(__file__))
source, build = sys.argv[1], sys.argv[2]
runner = os.path.join(here, "doc_commands.py")


def run(fixture):
    p = subprocess.run([sys.executable, runner, "--source", os.path.join(here, "fixtures", fixture),
                        "--checkout", source, "--build", build, "--timeout", "120"],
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
check("2 documented command(s) do not run" in out, "fail: counts the failures", out)

rc, out = run("bad_marker")
check(rc == 1 and "README.md:3: unknown docs-test marker" in out,
      "bad_marker: a misspelt marker is an error naming its line", out)

if failed:
    print("\n\n".join(failed))
    sys.exit(1)
print("docs runner: all cases pass")
