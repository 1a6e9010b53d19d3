#!/usr/bin/python3
"""Runs every command of the documentation as written, and fails naming the file and line of
each one that does not run.

What it reads: README.md, docs/*.md and every README.md below the checkout that git tracks (a
page must be `git add`ed; without git: every one but in build trees, hidden directories, out/,
results/, shards/ and this test's own fixtures/); in them every fenced block opened by ```sh or
```bash. Each command of a block (a line, with its `\\` continuation lines; blank and comment
lines skipped) runs with `bash -e -o pipefail -c` and must exit with status 0.

Where it runs: each markdown file in a fresh scratch directory that looks like a clean clone of
the checkout: its tracked top-level entries linked in (config/, data/, examples/, scripts/ ...;
without git: every entry but build trees, hidden ones, out/, results/ and shards/), so nothing
an earlier run of the pages or a user left in the checkout (out/, results/, shards/, side.gif)
is there, with a `build/` of its own: `build/bin/` holds the build's programs, `build/python` and
the rest of the build tree are linked. The blocks of one file run in order in the same
directory, so a later command may use what an earlier one wrote (as a reader following the page
would); files do not share directories.

PATH is the user's, as README.md tells them: the pages call `build/bin/softmpc` from the
checkout's root. A bare `softmpc` finds a stub that fails as a shell does without one on PATH
("softmpc: command not found", exit 127), even where a softmpc is installed; and a bare
`softmpc` in any shell block, skipped ones included, is an error before anything runs.

Short runs: `softmpc run`, `softmpc suite` and `softmpc paper` get `--duration SECONDS` appended
(default 2, --duration), the run length override every one of them takes (the last --duration
given counts), so the docs test the commands and their outputs, not the figures' numbers.

Skipping: a block is not run only when an HTML comment right before its fence says so, with a
reason:

    <!-- docs-test: skip: installs packages and runs the whole test suite -->
    ```sh
    scripts/test.sh
    ```

(invisible in rendered markdown). Any other `docs-test:` comment is an error, so a typo does not
skip silently. Use it for what a test must not do: install packages, run the whole test suite or
the full paper, build, or need a cluster's environment.

Pages run side by side (--jobs, default 2), each page's commands in order.

  doc_commands.py --source DIR --build DIR [--checkout DIR] [--duration S] [--timeout S]
                  [--jobs N] [--only FILE] [--list]
"""
import argparse
import concurrent.futures
import glob
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

FENCE_OPEN = re.compile(r"^```(sh|bash)\s*$")
FENCE = re.compile(r"^```")
MARKER = re.compile(r"^\s*<!--\s*docs-test:(.*?)-->\s*$")
SKIP = re.compile(r"^\s*skip:\s*(\S.*?)\s*$")
SHORTENED = ("run", "suite", "paper")
FIXTURES = os.path.join(os.path.dirname(os.path.abspath(__file__)), "fixtures")  # not docs
# Not a clean clone's (what the pages and their readers write into the checkout).
UNTRACKED_TOP = ("out", "results", "shards")
# `softmpc` as a command word: at a line's or a pipeline's start, after an environment
# assignment, `exec`/`time`/`nohup`, or xargs' -I{}.
BARE = re.compile(r"(?:^\s*|[;&|(]\s*|\b(?:exec|time|nohup|then|do)\s+|\S+=\S*\s+|-I\s*\{\}\s+)"
                  r"softmpc(?=\s|$)")


class Command:
    def __init__(self, file, line, text):
        self.file, self.line, self.text = file, line, text

    def where(self):
        return f"{self.file}:{self.line}"


class DocError(Exception):
    pass


def tracked(directory):
    """The files git tracks below `directory` (relative paths that exist), or None outside a git
    checkout (or without git)."""
    try:
        p = subprocess.run(["git", "-C", directory, "ls-files", "-z"], stdout=subprocess.PIPE,
                           stderr=subprocess.DEVNULL)
    except OSError:
        return None
    if p.returncode != 0:
        return None
    names = [n for n in p.stdout.decode("utf-8", "replace").split("\0") if n]
    return [n for n in names if os.path.lexists(os.path.join(directory, n))]


def under(path, directory):
    real, d = os.path.realpath(path), os.path.realpath(directory)
    return real == d or real.startswith(d + os.sep)


def markdown_files(source):
    files = [os.path.join(source, "README.md")]
    files += sorted(glob.glob(os.path.join(source, "docs", "*.md")))
    own_fixtures = os.path.realpath(FIXTURES)
    known = tracked(source)
    if known is not None:
        known = set(known)
        files = [f for f in files if os.path.relpath(f, source) in known]
        skip_fixtures = not under(source, own_fixtures)  # the runner's own test reads them
        files += sorted(os.path.join(source, n) for n in known
                        if os.path.basename(n) == "README.md" and os.path.dirname(n) and
                        not (skip_fixtures and under(os.path.join(source, n), own_fixtures)))
        return list(dict.fromkeys(files))
    for root, dirs, names in os.walk(source):
        rel = os.path.relpath(root, source)
        dirs[:] = sorted(d for d in dirs if not d.startswith(".") and not d.startswith("build")
                         and not (rel == "." and d in UNTRACKED_TOP)
                         and os.path.realpath(os.path.join(root, d)) != own_fixtures)
        if rel != "." and "README.md" in names:
            files.append(os.path.join(root, "README.md"))
    seen, out = set(), []
    for f in files:
        if os.path.isfile(f) and f not in seen:
            seen.add(f)
            out.append(f)
    return out


def parse(path, shown):
    """The commands of a markdown file, and the skipped blocks (line, reason)."""
    lines = open(path, encoding="utf-8").read().split("\n")
    commands, skipped = [], []
    pending_skip = None  # (line, reason) of a marker waiting for its block
    i = 0
    while i < len(lines):
        line = lines[i]
        m = MARKER.match(line)
        if m:
            s = SKIP.match(m.group(1))
            if not s:
                raise DocError(f"{shown}:{i + 1}: unknown docs-test marker '{line.strip()}' "
                               "(expected <!-- docs-test: skip: REASON -->)")
            pending_skip = (i + 1, s.group(1))
            i += 1
            continue
        if FENCE.match(line):
            is_shell = bool(FENCE_OPEN.match(line))
            start = i
            i += 1
            body = []
            while i < len(lines) and not FENCE.match(lines[i]):
                body.append((i + 1, lines[i]))
                i += 1
            if i == len(lines):
                raise DocError(f"{shown}:{start + 1}: code block never closed")
            i += 1
            if pending_skip and not is_shell:
                raise DocError(f"{shown}:{pending_skip[0]}: a skip marker before a block that "
                               "is not ```sh or ```bash")
            if is_shell:
                for number, text in body:
                    code = text.split(" #")[0] if not text.lstrip().startswith("#") else ""
                    if BARE.search(code):
                        raise DocError(f"{shown}:{number}: a bare `softmpc`: write "
                                       "build/bin/softmpc (as README.md tells readers, the "
                                       "pages' commands run from the checkout's root)")
                if pending_skip:
                    skipped.append((start + 1, pending_skip[1]))
                else:
                    commands += split_commands(shown, body)
            pending_skip = None
            continue
        if pending_skip and line.strip():
            raise DocError(f"{shown}:{pending_skip[0]}: a skip marker not right before a "
                           "```sh or ```bash block")
        i += 1
    if pending_skip:
        raise DocError(f"{shown}:{pending_skip[0]}: a skip marker with no block after it")
    return commands, skipped


def split_commands(shown, body):
    commands, current, first = [], [], None
    for number, text in body:
        if not current and (not text.strip() or text.lstrip().startswith("#")):
            continue
        if not current:
            first = number
        current.append(text)
        if text.rstrip().endswith("\\"):
            continue
        commands.append(Command(shown, first, "\n".join(current)))
        current = []
    if current:
        raise DocError(f"{shown}:{first}: the command ends in a '\\' continuation")
    return commands


def top_level_entries(checkout):
    """What a clean clone of the checkout holds at its top: the tracked entries (without git,
    every entry but build trees, hidden ones and what the pages write)."""
    known = tracked(checkout)
    if known is not None:
        return sorted({n.split("/")[0] for n in known} - {"build"})
    return sorted(n for n in os.listdir(checkout) if not n.startswith(".") and
                  not n.startswith("build") and n not in UNTRACKED_TOP)


def make_scratch(source, build, duration):
    """A directory that looks like a clean clone of the checkout with its own build/ (wrapped
    softmpc)."""
    scratch = tempfile.mkdtemp(prefix="softmpc-docs-")
    for name in top_level_entries(source):
        os.symlink(os.path.join(source, name), os.path.join(scratch, name))
    sbuild = os.path.join(scratch, "build")
    os.mkdir(sbuild)
    for name in os.listdir(build):
        if name != "bin":
            os.symlink(os.path.join(build, name), os.path.join(sbuild, name))
    sbin = os.path.join(sbuild, "bin")
    os.mkdir(sbin)
    real_bin = os.path.join(build, "bin")
    for name in os.listdir(real_bin):
        target = os.path.join(real_bin, name)
        if name == "softmpc":
            with open(os.path.join(sbin, name), "w") as f:
                f.write("#!/bin/sh\n"
                        "# tests/docs/doc_commands.py: short runs for the docs test.\n"
                        f'case "$1" in {"|".join(SHORTENED)}) '
                        f'exec "{target}" "$@" --duration {duration} ;; esac\n'
                        f'exec "{target}" "$@"\n')
            os.chmod(os.path.join(sbin, name), 0o755)
        else:
            os.symlink(target, os.path.join(sbin, name))
    return scratch


def run_file(path, shown, args):
    """Runs the file's commands; returns (report lines, failures)."""
    commands, skipped = parse(path, shown)
    log = [f"{shown}:{line}: skipped block ({reason})" for line, reason in skipped]
    if args.list:
        return log + [f"{c.where()}: {c.text}" for c in commands], []
    if not commands:
        return log, []
    scratch = make_scratch(args.checkout, args.build, args.duration)
    # The user's PATH, with nothing of softmpc on it: a bare `softmpc` fails as in a fresh shell.
    stub = tempfile.mkdtemp(prefix="softmpc-docs-path-")
    with open(os.path.join(stub, "softmpc"), "w") as f:
        f.write("#!/bin/sh\n"
                "echo 'bash: softmpc: command not found (tests/docs/doc_commands.py: the docs "
                "call build/bin/softmpc, README.md)' >&2\nexit 127\n")
    os.chmod(os.path.join(stub, "softmpc"), 0o755)
    env = dict(os.environ)
    env["PATH"] = stub + os.pathsep + env.get("PATH", "")
    env.pop("SOFTMPC_DATA_DIR", None)
    failures = []
    try:
        for c in commands:
            t0 = time.monotonic()
            try:
                p = subprocess.run(["bash", "-e", "-o", "pipefail", "-c", c.text], cwd=scratch,
                                   env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                   stdin=subprocess.DEVNULL, timeout=args.timeout)
                rc, out = p.returncode, p.stdout.decode("utf-8", "replace")
            except subprocess.TimeoutExpired as e:
                rc, out = f"timeout after {args.timeout} s", (e.stdout or b"").decode(
                    "utf-8", "replace")
            dt = time.monotonic() - t0
            one_line = " ".join(c.text.replace("\\\n", " ").split())
            if rc == 0:
                log.append(f"{c.where()}: ok ({dt:.1f} s): {one_line}")
            else:
                tail = "\n".join("    " + l for l in out.rstrip().split("\n")[-15:])
                failures.append(f"{c.where()}: exit {rc}: {one_line}\n{tail}")
                log.append(f"{c.where()}: FAILED ({dt:.1f} s, exit {rc}): {one_line}\n{tail}")
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
        shutil.rmtree(stub, ignore_errors=True)
    return log, failures


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--source", required=True, help="the checkout (its markdown and files)")
    ap.add_argument("--build", required=True, help="the build tree (bin/softmpc, python/)")
    ap.add_argument("--checkout", help="what the scratch directories mirror (default: --source)")
    ap.add_argument("--duration", default="2", help="--duration for softmpc run/suite/paper")
    ap.add_argument("--timeout", type=float, default=240, help="per command (s)")
    ap.add_argument("--only", action="append", default=[],
                    help="only this markdown file (relative to --source); repeatable")
    ap.add_argument("--jobs", type=int, default=2, help="pages run at once")
    ap.add_argument("--list", action="store_true", help="list the commands, run none")
    args = ap.parse_args()
    args.source = os.path.abspath(args.source)
    args.build = os.path.abspath(args.build)
    args.checkout = os.path.abspath(args.checkout or args.source)
    if not os.access(os.path.join(args.build, "bin", "softmpc"), os.X_OK):
        print(f"doc_commands: no {args.build}/bin/softmpc (build it first)", file=sys.stderr)
        return 2
    files = markdown_files(args.source)
    if args.only:
        wanted = {os.path.normpath(os.path.join(args.source, f)) for f in args.only}
        files = [f for f in files if os.path.normpath(f) in wanted]
        if len(files) != len(wanted):
            print(f"doc_commands: --only names a file that is not documentation: {args.only}",
                  file=sys.stderr)
            return 2
    try:  # every page parses (markers included) before anything runs
        for f in files:
            parse(f, os.path.relpath(f, args.source))
    except DocError as e:
        print(f"doc_commands: {e}", file=sys.stderr)
        return 1
    failures = []
    # Pages run side by side (each in its own directory), their reports printed whole.
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        jobs = [pool.submit(run_file, f, os.path.relpath(f, args.source), args) for f in files]
        for job in jobs:
            log, failed = job.result()
            if log:
                print("\n".join(log), flush=True)
            failures += failed
    if failures:
        print(f"\n{len(failures)} documented command(s) do not run as written:", file=sys.stderr)
        for f in failures:
            print(f, file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
