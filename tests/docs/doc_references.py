#!/usr/bin/python3
"""Every document the project's files point to is in the repository.

Reads every tracked text file (`git ls-files`; without git, every file below the checkout but
build trees and hidden directories) and fails, naming file and line, on:
  - a name of the development documents that are not part of the project (DESIGN.md,
    STYLE.md, anything under ../shared) or an absolute path of the development machine;
  - a markdown link [text](target) in a .md file whose target (not a URL or an anchor) does
    not exist relative to that file;
  - a repository path to a markdown page (`docs/solver.md`, `data/sopra/README.md`: a path
    starting at a top-level directory of the checkout) that does not exist.

  doc_references.py SOURCE_DIR
"""
import os
import re
import subprocess
import sys

OUTSIDE = re.compile(r"\b(DESIGN|STYLE)\.md\b|\.\./shared\b|/work/(main|shared)\b")
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
PAGE = re.compile(r"(?<![\w./-])((?:[\w.-]+/)+[\w.-]+\.md)\b")
SELF = os.path.abspath(__file__)


def tracked_files(root):
    try:
        out = subprocess.run(["git", "-C", root, "ls-files", "-z"], check=True,
                             capture_output=True).stdout.decode()
        return [f for f in out.split("\0") if f]
    except (OSError, subprocess.CalledProcessError):
        files = []
        for d, dirs, names in os.walk(root):
            dirs[:] = [x for x in dirs if not x.startswith(".") and not x.startswith("build")]
            files += [os.path.relpath(os.path.join(d, n), root) for n in names]
        return files


def text_of(path):
    try:
        with open(path, encoding="utf-8") as f:
            return f.read()
    except (UnicodeDecodeError, OSError):
        return None


def main():
    root = os.path.abspath(sys.argv[1])
    top = {e for e in os.listdir(root) if os.path.isdir(os.path.join(root, e))}
    problems, checked = [], 0
    for rel in tracked_files(root):
        path = os.path.join(root, rel)
        if os.path.abspath(path) == SELF or rel.endswith(".csv") or os.path.islink(path):
            continue
        text = text_of(path)
        if text is None:
            continue
        for n, line in enumerate(text.splitlines(), 1):
            where = f"{rel}:{n}"
            m = OUTSIDE.search(line)
            if m:
                problems.append(f"{where}: names '{m.group(0)}', which is not in the repository")
            if rel.endswith(".md"):
                for target in LINK.findall(line):
                    if re.match(r"^[a-z]+:|^#", target):
                        continue
                    file = target.split("#")[0]
                    checked += 1
                    if file and not os.path.exists(os.path.join(os.path.dirname(path), file)):
                        problems.append(f"{where}: link to '{target}', which does not exist")
            for page in PAGE.findall(line):
                if page.split("/")[0] not in top:
                    continue  # an output name (out/paper/paper.md) or a relative page
                checked += 1
                if not os.path.exists(os.path.join(root, page)):
                    problems.append(f"{where}: names '{page}', which does not exist")
    for p in problems:
        print(p)
    print(f"{checked} references checked, {len(problems)} broken")
    if checked == 0:
        print("no reference found: the checkout or the patterns are wrong")
        return 1
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
