#!/usr/bin/python3
"""scripts/doc_tables.py on the fixture checkout tests/docs/fixtures/tables (a page with a
table of a figure's runs, one of its Numbers table and one of a suite's runs, and the paper and
suite outputs): the page as written agrees, a check that finds no table does not; a planted
wrong digit, a missing row, a row the marker does not list and a cell with a number too many
each fail naming the page's line, table, row and column and both numbers; update rewrites the
page back to the fixture and records the figures, and check --recorded then holds the page to
those records.

  tables_test.py SOURCE_DIR
"""
import os
import shutil
import subprocess
import sys
import tempfile

source = sys.argv[1]
tool = os.path.join(source, "scripts", "doc_tables.py")
fixture = os.path.join(source, "tests", "docs", "fixtures", "tables")
PAGE = os.path.join("docs", "page.md")
failed = []


def scratch(tmp, replace=()):
    """A copy of the fixture checkout, its page edited by (old, new) pairs (each must occur)."""
    d = tempfile.mkdtemp(dir=tmp)
    shutil.copytree(fixture, d, dirs_exist_ok=True)
    path = os.path.join(d, PAGE)
    text = open(path, encoding="utf-8").read()
    for old, new in replace:
        if old not in text:
            sys.exit(f"the fixture page no longer holds {old!r}: update tables_test.py")
        text = text.replace(old, new, 1)
    open(path, "w", encoding="utf-8").write(text)
    return d


def tool_run(checkout, *args):
    p = subprocess.run([sys.executable, tool, *args, "--source", checkout],
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    return p.returncode, p.stdout.decode()


def check(cond, what, out):
    if not cond:
        failed.append(f"{what}\n--- output ---\n{out}")


def expect_failure(tmp, what, replace, *messages):
    d = scratch(tmp, replace)
    rc, out = tool_run(d, "check", "--out", os.path.join(d, "output"))
    check(rc == 1, f"{what}: expected exit 1, got {rc}", out)
    for m in messages:
        check(m in out, f"{what}: the report names {m!r}", out)
    return d


with tempfile.TemporaryDirectory() as tmp:
    d = scratch(tmp)
    rc, out = tool_run(d, "check", "--out", os.path.join(d, "output"))
    check(rc == 0 and "3 table(s) of figure(s) fig_a, fig_b: checked, 0 problem(s)" in out,
          "the fixture page agrees with its output", out)
    rc, out = tool_run(d, "list")
    check(rc == 0 and f"{PAGE}:5: figure fig_a (runs), 3 rows" in out
          and f"{PAGE}:22: figure fig_a (numbers), 2 rows" in out, "list", out)

    rc, out = tool_run(d, "check", "--out", os.path.join(d, "suite_output"))
    check(rc == 0 and "1 table(s) of figure(s) demo_fixture: checked, 0 problem(s)" in out,
          "a suite's output: its tables agree", out)
    rc, out = tool_run(scratch(tmp, [("3.2 mm, 3.3 mm", "3.2 mm, 3.4 mm")]), "check", "--out",
                       os.path.join(d, "suite_output"))
    check(rc == 1 and "row '`circle`', column 2 'mpc: mean, worst seed': the page says 3.4, the "
          "output gives 3.3" in out, "a suite's output: a wrong digit", out)
    rc, out = tool_run(d, "check", "--out", os.path.join(d, "output"), "--figure", "fig_b")
    check(rc == 0 and "1 table(s) of figure(s) fig_b: checked, 0 problem(s)" in out,
          "a table of two figures is one of each", out)
    empty = scratch(tmp)
    os.remove(os.path.join(empty, PAGE))
    rc, out = tool_run(empty, "check", "--out", os.path.join(empty, "output"))
    check(rc == 1 and "no page marks a table of figure(s) fig_a, fig_b" in out,
          "a check of no table fails", out)

    # A wrong digit in a runs table (the worst seed of a negative number) and in a Numbers one.
    expect_failure(tmp, "wrong digit", [("/ −0.31 |", "/ −0.32 |")],
                   f"{PAGE}:16: table fig_a (line 5), row 'CVODE', column 2 'mpc': "
                   "the page says −0.32, the output gives -0.31")
    expect_failure(tmp, "wrong digit, Numbers",
                   [("107.0 [105.4, 107.7] mm", "107.0 [105.4, 107.6] mm")],
                   f"{PAGE}:34: table fig_a (line 22), row '`run_2`', column 3 "
                   "'twin: median [min, max]': the page says 107.6, the output gives 107.7")
    # A rounding the page writes to another digit than the mean's: 12.5 is the mean, 12.6 not.
    expect_failure(tmp, "wrong last digit in bold", [("**12.5**", "**12.6**")],
                   "row 'CVODE', column 3 'pid': the page says 12.6, the output gives 12.5")
    d = expect_failure(tmp, "missing row",
                       [("| Bullet | 1.33 mm / 1.012 / 0.2 | 25.3 / 1.22 | 8 |\n", "")],
                       f"{PAGE}:14: table fig_a (line 5), row 'Bullet': the marker's row "
                       "is not in the page's table")
    expect_failure(tmp, "unknown row", [("| not from the figure |", "| Bulet |")],
                   "row 'Bulet': a row the marker does not list",
                   "row 'not from the figure': the marker's row is not in the page's table")
    expect_failure(tmp, "a number too many", [("25.3 / 1.22", "25.3 / 1.22 / 3")],
                   "row 'Bullet', column 3 'pid': the page writes 3 number(s) ('25.3 / 1.22 / 3'), "
                   "the marker's cell has 2")
    expect_failure(tmp, "wrong digit, second figure of a table",
                   [("| fig_b | 6.6 |", "| fig_b | 6.7 |")],
                   "row 'fig_b', column 2 'mpc': the page says 6.7, the output gives 6.6")
    expect_failure(tmp, "a number where the output has none", [("| – |", "| 1.0 |")],
                   "row '`run_2`', column 4 'nominal': no line of figure fig_a with")

    # update: the missing row back (numbers from the output, written like the row above) and a
    # wrong digit rewritten: the page is the fixture's again; the figures' records are written.
    d = scratch(tmp, [("| Bullet | 1.33 mm / 1.012 / 0.2 | 25.3 / 1.22 | 8 |\n", ""),
                      ("**12.5**", "**12.9**"), ("| 66.1 mm |", "| 66.7 mm |")])
    rc, out = tool_run(d, "update", "--out", os.path.join(d, "output"))
    check(rc == 0 and "rewritten, 0 problem(s)" in out, "update", out)
    page = open(os.path.join(d, PAGE), encoding="utf-8").read()
    want = open(os.path.join(fixture, PAGE), encoding="utf-8").read()
    check(page.replace("| Bullet | 1.33 mm / 1.012 / 0.20 | **25.3** / 1.22 | 7 |",
                       "| Bullet | 1.33 mm / 1.012 / 0.2 | 25.3 / 1.22 | 8 |") == want,
          "update rewrites the page to the output's numbers (the missing row in its place, "
          "written like the row above, its unchecked cell that row's)", page)
    for record in ("fig_a.csv", "fig_a_numbers.csv", "fig_b.csv"):  # not demo_fixture's
        check(os.path.exists(os.path.join(d, "docs", "data", record)), f"update writes {record}",
              out)
    check(not os.path.exists(os.path.join(d, "docs", "data", "fig_b_numbers.csv")),
          "update records only what the pages use (no table of fig_b's Numbers)", out)

    rc, out = tool_run(d, "update", "--out", os.path.join(d, "suite_output"))
    check(rc == 0 and os.path.exists(os.path.join(d, "docs", "data", "demo_fixture.csv")),
          "update from a suite's output records it", out)

    # check --recorded: against the records, without the outputs.
    shutil.rmtree(os.path.join(d, "output"))
    shutil.rmtree(os.path.join(d, "suite_output"))
    rc, out = tool_run(d, "check", "--recorded")
    check(rc == 0 and "checked, 0 problem(s)" in out, "check --recorded after update", out)
    text = page.replace("| 81.8 [78.8, 88.6] mm |", "| 81.8 [78.8, 88.5] mm |")
    open(os.path.join(d, PAGE), "w", encoding="utf-8").write(text)
    rc, out = tool_run(d, "check", "--recorded")
    check(rc == 1 and "the page says 88.5, the output gives 88.6" in out,
          "check --recorded catches a wrong digit", out)
    os.remove(os.path.join(d, "docs", "data", "fig_a_numbers.csv"))
    rc, out = tool_run(d, "check", "--recorded")
    check(rc == 1 and "figure fig_a has no record docs/data/fig_a_numbers.csv" in out,
          "check --recorded without a record names the one missing", out)

for f in failed:
    print("FAIL:", f)
print(f"{len(failed)} failure(s)")
sys.exit(1 if failed else 0)
