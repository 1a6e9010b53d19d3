#!/usr/bin/python3
"""The result tables of the documentation, checked against a figure's output or rewritten from it.

A table that comes from a figure of `softmpc paper` carries a marker, an HTML comment right above
it (the next line that is not blank starts the table) that names the figure and what each cell's
numbers are:

    <!-- doc-table
    figure: circle                  # the figure of `softmpc paper` (or the suite) they come from;
                                    # a list: the rows of each (select by their `figure` column)
    source: runs                    # runs (default): its rows of paper_summary.csv; numbers: its
                                    # "Numbers" tables in paper.md, one row per table line
    where: {scenario: circle}       # a filter on every cell's rows
    row_key: plant                  # rows: the first cell's text -> a value of row_key (or a
    rows:                           # filter {column: value, ...}; null: a row not checked)
      "CVODE, ideal valves": cvode_ideal_valves
    column_key: controller          # columns: the data columns after the first, in order: a value
    columns: [robust_mpc, osc]      # of column_key, a filter (a `cell:` key in it overrides the
                                    # table's), or null: a column not checked
    cell: [rmse_m*mm, path_ratio]   # the numbers of each cell, in the order the cell writes them
    -->

A quantity is `[AGG:]COLUMN[*SCALE]`: AGG is how the rows a cell selects are combined (mean,
the default; median, min, max), SCALE a number or mm (1e3) or % (100). With `source: numbers`
COLUMN is a column of the figure's table and stands for every number of its cell there
(`replays`: "81.8 [78.8, 88.6]" is three) or one of them (`replays.0`); the filters select one
line of that table by its text.

Every number of a marked table is checked to the digit the page writes it with: formatted with
as many decimals as the page's, it must read the same. A cell without a number ("–") agrees
with an output that has no row for it. A row of the marker the table lacks, a row the marker
does not know and a cell with another count of numbers are errors too.

  doc_tables.py check  --out DIR [--figure F ...]   the tables of DIR's figures against DIR
  doc_tables.py check  --recorded                    every table against its figure's record
  doc_tables.py update --out DIR [--figure F ...]   rewrite those tables' numbers from DIR and
                                                     record DIR's figures (docs/data/); a
                                                     marker's row the table lacks is added
  doc_tables.py list                                 the marked tables

DIR is the output of `softmpc paper` (paper_summary.csv, paper.md), or of `softmpc suite`
(summary.csv; `figure:` then names the suite). The record of a figure, docs/data/FIGURE.csv
(and FIGURE_numbers.csv for `source: numbers`), holds the columns the pages use of every run of
the output `update` last read; `check --recorded` is how the pages are checked against
figures too long to rerun in the test suite, or whose numbers move with the machine's load.
`--source` names the checkout (default: this script's); every *.md under it is read except
build*/, out/, hidden directories and tests/docs/fixtures. Exit status 0: every number agrees
(or was rewritten); 1: a difference, each one printed as page:line, table, row, column, the
page's number and the output's.
"""
import argparse
import csv
import io
import json
import math
import os
import re
import statistics
import sys

import yaml

KEYS = ["figure", "scenario", "controller", "plant", "seed", "sweep_value"]
AGGREGATES = {"mean": statistics.fmean, "median": statistics.median, "min": min, "max": max}
SCALES = {"mm": 1e3, "%": 100.0}
MARKER = re.compile(r"^<!--\s*doc-table\b(.*?)-->", re.S | re.M)
NUMBER = re.compile(r"(?<![\w.])([−-]?)(\d+(?:\.\d+)?)(?![\w.])")


class Failure(Exception):
    pass


class NoRows(Failure):
    pass


# --- the pages ------------------------------------------------------------------------------

def pages(source):
    """Every *.md of the checkout but those of build trees, out/, hidden directories and the
    fixtures of the docs tests (tests/docs/fixtures: pages of no figure)."""
    fixtures = os.path.realpath(os.path.join(source, "tests", "docs", "fixtures"))
    for top, dirs, files in os.walk(source):
        def skipped(d):
            path = os.path.join(top, d)
            return (d.startswith(".") or d.startswith("build") or (top == source and d == "out")
                    or os.path.realpath(path) == fixtures
                    or os.path.exists(os.path.join(path, "CMakeCache.txt")))
        dirs[:] = sorted(d for d in dirs if not skipped(d))
        for f in sorted(files):
            if f.endswith(".md"):
                yield os.path.join(top, f)


def split_row(line):
    cells = line.strip().strip("|").split("|")
    return [c.strip() for c in cells]


class Table:
    """A marked table of a page: its marker's spec and its lines (index into the page's lines)."""

    def __init__(self, page, rel, lines, marker_line, spec_text):
        self.page, self.rel, self.lines, self.marker_line = page, rel, lines, marker_line
        try:
            self.spec = yaml.safe_load(spec_text) or {}
        except yaml.YAMLError as e:
            raise Failure(f"{rel}:{marker_line}: doc-table marker is not YAML: {e}")
        for key in self.spec:
            if key not in ("figure", "source", "where", "row_key", "rows", "column_key",
                           "columns", "cell", "name"):
                raise Failure(f"{rel}:{marker_line}: doc-table marker: unknown key '{key}'")
        if "figure" not in self.spec or "rows" not in self.spec or "columns" not in self.spec:
            raise Failure(f"{rel}:{marker_line}: doc-table marker needs figure, rows and columns")
        figure = self.spec["figure"]
        self.figures = [str(f) for f in figure] if isinstance(figure, list) else [str(figure)]
        self.figure = ", ".join(self.figures)
        self.source = self.spec.get("source", "runs")
        if self.source not in ("runs", "numbers"):
            raise Failure(f"{rel}:{marker_line}: doc-table source '{self.source}': runs or numbers")
        self.name = self.spec.get("name", f"{self.figure} (line {marker_line})")
        # The table: the first non-blank line after the marker's end, then every '|' line.
        i = marker_line - 1 + spec_text.count("\n") + 1
        while i < len(lines) and not lines[i].strip():
            i += 1
        if i >= len(lines) or not lines[i].lstrip().startswith("|"):
            raise Failure(f"{rel}:{marker_line}: no table right after the doc-table marker")
        self.header = i
        j = i
        while j < len(lines) and lines[j].lstrip().startswith("|"):
            j += 1
        self.end = j
        self.columns_text = split_row(lines[i])[1:]

    def body(self):
        """(line index, cells) of each row after the header and the rule."""
        return [(k, split_row(self.lines[k])) for k in range(self.header + 2, self.end)]

    def where(self, line_no):
        return f"{self.rel}:{line_no + 1}: table {self.name}"


def read_tables(source):
    tables = []
    for page in pages(source):
        text = open(page, encoding="utf-8").read()
        if "doc-table" not in text:
            continue
        lines = text.split("\n")
        rel = os.path.relpath(page, source)
        for m in MARKER.finditer(text):
            line = text.count("\n", 0, m.start()) + 1
            tables.append(Table(page, rel, lines, line, m.group(0)[len("<!--"):-len("-->")]
                                .split("doc-table", 1)[1]))
    return tables


# --- the figures' outputs -------------------------------------------------------------------

def numbers_tables(paper_md):
    """{figure: [row dicts]} of the lines of the tables under each figure's '### Numbers'."""
    out, figure, in_numbers, header = {}, None, False, None
    for line in open(paper_md, encoding="utf-8").read().split("\n"):
        m = re.match(r"^# Figure: (\S+)", line)
        if m:
            figure, in_numbers, header = m.group(1), False, None
            continue
        if line.startswith("### "):
            in_numbers, header = line.strip() == "### Numbers", None
            continue
        if not (figure and in_numbers):
            continue
        if line.startswith("|"):
            cells = split_row(line)
            if header is None:
                header = cells
            elif not set(line.replace("|", "").strip()) <= set("-: "):
                out.setdefault(figure, []).append(dict(zip(header, cells)))
        else:
            header = None
    return out


class Output:
    """The rows of each figure: {(figure, source): [dict]}."""

    def __init__(self):
        self.rows = {}

    @staticmethod
    def from_output(directory):
        """A paper output (paper_summary.csv, paper.md), or a suite's (summary.csv, suite.json:
        its rows are the figure named as the suite)."""
        o = Output()
        summary = os.path.join(directory, "paper_summary.csv")
        suite = os.path.join(directory, "suite.json")
        if not os.path.exists(summary) and os.path.exists(suite):
            with open(suite, encoding="utf-8") as f:
                name = json.load(f).get("suite")
            with open(os.path.join(directory, "summary.csv"), newline="") as f:
                o.rows[(name, "runs")] = [dict(row, figure=name) for row in csv.DictReader(f)]
            return o
        if not os.path.exists(summary):
            raise Failure(f"{directory}: no paper_summary.csv (the output of softmpc paper) nor "
                          f"suite.json (of softmpc suite)")
        with open(summary, newline="") as f:
            for row in csv.DictReader(f):
                o.rows.setdefault((row["figure"], "runs"), []).append(row)
        md = os.path.join(directory, "paper.md")
        if os.path.exists(md):
            for figure, rows in numbers_tables(md).items():
                o.rows[(figure, "numbers")] = rows
        return o

    def figures(self):
        return sorted({f for f, s in self.rows if s == "runs"})


def record_path(source, figure, kind):
    name = figure + ("_numbers" if kind == "numbers" else "") + ".csv"
    return os.path.join(source, "docs", "data", name)


def read_record(source, figure, kind):
    path = record_path(source, figure, kind)
    if not os.path.exists(path):
        return None
    with open(path, newline="", encoding="utf-8") as f:
        lines = [line for line in f if not line.startswith("#")]
    return list(csv.DictReader(io.StringIO("".join(lines))))


def write_record(source, figure, kind, rows, columns):
    path = record_path(source, figure, kind)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w", newline="", encoding="utf-8") as f:
        f.write(f"# The columns the pages' tables use of figure {figure}'s output "
                f"({'its Numbers tables' if kind == 'numbers' else 'its runs'}), written by "
                f"scripts/doc_tables.py update; do not edit\n")
        w = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore", lineterminator="\n")
        w.writeheader()
        for row in rows:
            w.writerow(row)


# --- the cells --------------------------------------------------------------------------------

def parse_quantity(q, where):
    m = re.fullmatch(r"(?:(\w+):)?([^*:]+?)(?:\*(\S+))?", str(q).strip())
    if not m:
        raise Failure(f"{where}: quantity '{q}': write [AGG:]COLUMN[*SCALE]")
    agg, column, scale = m.group(1) or "mean", m.group(2), m.group(3)
    if agg not in AGGREGATES:
        raise Failure(f"{where}: quantity '{q}': aggregate '{agg}' is not one of "
                      f"{', '.join(AGGREGATES)}")
    try:
        factor = SCALES[scale] if scale in SCALES else float(scale or 1)
    except ValueError:
        raise Failure(f"{where}: quantity '{q}': scale '{scale}' is not a number, mm or %")
    return agg, column, factor


def as_filter(value, key, what, where):
    if value is None:
        return None
    if isinstance(value, dict):
        return {k: v for k, v in value.items() if k != "cell"}
    if key is None:
        raise Failure(f"{where}: {what} '{value}' is a value, but the marker has no {what}_key")
    return {key: value}


def cell_numbers(table, out_rows, flt, quantities, where):
    """The values of one cell's quantities."""
    selected = [r for r in out_rows if all(str(r.get(k)) == str(v) for k, v in flt.items())]
    if not selected:
        raise NoRows(f"{where}: no {'runs' if table.source == 'runs' else 'line'} of figure "
                      f"{table.figure} with {flt}")
    values = []
    for q in quantities:
        agg, column, factor = parse_quantity(q, where)
        if table.source == "runs":
            if column not in selected[0]:
                raise Failure(f"{where}: figure {table.figure}'s runs have no column '{column}'")
            values.append(AGGREGATES[agg]([float(r[column]) for r in selected]) * factor)
            continue
        if len(selected) != 1:
            raise Failure(f"{where}: {len(selected)} lines of figure {table.figure}'s numbers "
                          f"match {flt}, one must")
        name, _, index = column.partition(".")
        if name not in selected[0]:
            raise Failure(f"{where}: figure {table.figure}'s numbers have no column '{name}'")
        found = [float(m.group(1).replace("−", "-") + m.group(2))
                 for m in NUMBER.finditer(selected[0][name])]
        if index:
            found = [found[int(index)]] if int(index) < len(found) else []
            if not found:
                raise Failure(f"{where}: figure {table.figure}'s '{name}' has no number {index}")
        values += [v * factor for v in found]
    return values


def format_like(value, text):
    """value written with as many decimals as the page's number `text`."""
    decimals = len(text.split(".")[1]) if "." in text else 0
    if math.isnan(value):
        return "nan"
    s = f"{value:.{decimals}f}"
    if float(s) == 0.0:
        s = s.lstrip("-")
    return s


def columns_of(table):
    cols = table.spec["columns"]
    if not isinstance(cols, list):
        raise Failure(f"{table.rel}:{table.marker_line}: doc-table columns must be a list")
    return cols


def quantities_of(table, column):
    cell = table.spec.get("cell")
    if isinstance(column, dict) and "cell" in column:
        cell = column["cell"]
    if cell is None:
        raise Failure(f"{table.rel}:{table.marker_line}: doc-table marker has no cell")
    return cell.split() if isinstance(cell, str) else list(cell)


def process(table, out_rows, fix):
    """The differences of one table (and with fix its lines rewritten); returns [message]."""
    problems = []
    rows = table.spec["rows"] or {}
    cols = columns_of(table)
    base = dict(table.spec.get("where") or {})
    base_where = f"{table.rel}:{table.marker_line}: table {table.name}"
    if len(table.columns_text) != len(cols):
        problems.append(f"{base_where}: the page's table has {len(table.columns_text)} data "
                        f"columns, the marker names {len(cols)}")
        return problems
    seen = set()
    body = table.body()
    for k, cells in body:
        label = cells[0]
        where = f"{table.where(k)}, row '{label}'"
        if label not in rows:
            problems.append(f"{where}: a row the marker does not list")
            continue
        seen.add(label)
        row_filter = as_filter(rows[label], table.spec.get("row_key"), "row", where)
        if row_filter is None:
            continue
        new_cells = list(cells)
        for c, column in enumerate(cols, start=1):
            col_filter = as_filter(column, table.spec.get("column_key"), "column", where)
            if col_filter is None:
                continue
            cwhere = f"{where}, column {c + 1} '{table.columns_text[c - 1]}'"
            text = cells[c] if c < len(cells) else ""
            found = list(NUMBER.finditer(text))
            try:
                values = cell_numbers(table, out_rows, {**base, **row_filter, **col_filter},
                                      quantities_of(table, column), cwhere)
            except NoRows as e:
                if found:  # a cell without numbers ("–") where the output has none agrees
                    problems.append(str(e))
                continue
            except Failure as e:
                problems.append(str(e))
                continue
            if len(found) != len(values):
                problems.append(f"{cwhere}: the page writes {len(found)} number(s) ('{text}'), "
                                f"the marker's cell has {len(values)}")
                continue
            pieces, last = [], 0
            for m, v in zip(found, values):
                written = m.group(1).replace("−", "-") + m.group(2)
                expect = format_like(v, m.group(2))
                if float(written) == 0.0:  # -0.0 on the page is 0.0
                    written = written.lstrip("-")
                if written != expect:
                    problems.append(f"{cwhere}: the page says {m.group(1)}{m.group(2)}, the output "
                                    f"gives {expect} ({v:.6g})")
                sign = ("−" if "−" in text else "-") if expect.startswith("-") else ""
                pieces += [text[last:m.start()], sign + expect.lstrip("-")]
                last = m.end()
            pieces.append(text[last:])
            new_cells[c] = "".join(pieces)
        if fix:
            table.lines[k] = "| " + " | ".join(new_cells) + " |"
    for label in rows:
        if label not in seen:
            problems.append(f"{table.where(table.header)}, row '{label}': the marker's row is not "
                            f"in the page's table")
    return problems


def fill_missing_rows(table):
    """With update: the marker's rows the table lacks, each inserted after the row the marker
    lists before it, written like the checked row above it (its numbers are then rewritten and
    its unchecked cells are that row's: see to them)."""
    rows = table.spec["rows"] or {}
    added = 0
    for n, label in enumerate(rows):
        body = table.body()
        labels = [cells[0] for _, cells in body]
        if label in labels or not body:
            continue
        before = [labels.index(l) for l in list(rows)[:n] if l in labels]
        at = max(before) + 1 if before else 0
        checked = [i for i in range(len(body)) if body[i][1][0] in rows and
                   rows[body[i][1][0]] is not None]
        if rows[label] is not None and not checked:
            continue
        above = [i for i in checked if i < at]
        template = body[above[-1] if above else (checked[0] if checked else 0)][1]
        table.lines.insert(body[0][0] + at, "| " + " | ".join([label] + template[1:]) + " |")
        table.end += 1
        added += 1
    return added


# --- the commands -----------------------------------------------------------------------------

def used_columns(tables, figure, kind):
    columns = []
    for t in tables:
        if figure not in t.figures or t.source != kind:
            continue
        spec = t.spec
        names = list((spec.get("where") or {}).keys())
        for key in ("row_key", "column_key"):
            if spec.get(key):
                names.append(spec[key])
        for v in list((spec["rows"] or {}).values()) + list(spec["columns"]):
            if isinstance(v, dict):
                names += [k for k in v if k != "cell"]
        for column in spec["columns"]:
            if column is None:
                continue
            for q in quantities_of(t, column):
                names.append(parse_quantity(q, t.rel)[1].partition(".")[0])
        columns += names
    order = KEYS + sorted(set(columns) - set(KEYS))
    return [c for c in order if c in set(columns) or (kind == "runs" and c in KEYS)]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("command", choices=["check", "update", "list"])
    ap.add_argument("--out", help="the output directory of softmpc paper or softmpc suite")
    ap.add_argument("--recorded", action="store_true",
                    help="check against the figures' records in docs/data")
    ap.add_argument("--figure", action="append", default=[], help="only this figure's tables")
    here = os.path.dirname(os.path.realpath(__file__))
    ap.add_argument("--source", default=os.path.dirname(here),
                    help="the checkout whose pages are read (default: this script's)")
    args = ap.parse_args(argv)
    try:
        tables = read_tables(args.source)
        if args.command == "list":
            for t in tables:
                print(f"{t.rel}:{t.marker_line}: figure {t.figure} ({t.source}), "
                      f"{len(t.spec['rows'] or {})} rows")
            return 0
        if args.command == "update" and args.recorded:
            raise Failure("update rewrites from an output: give --out, not --recorded")
        if bool(args.out) == bool(args.recorded):
            raise Failure("give --out DIR (a softmpc paper output) or --recorded")
        if args.out:
            output = Output.from_output(args.out)
            figures = args.figure or output.figures()
            absent = [f for f in figures if (f, "runs") not in output.rows]
            if absent:
                raise Failure(f"{args.out} has no run of figure(s) {', '.join(absent)}")
        else:
            output = Output()
            figures = args.figure or sorted({f for t in tables for f in t.figures})
            for t in tables:
                for f in t.figures:
                    if f not in figures or (f, t.source) in output.rows:
                        continue
                    rows = read_record(args.source, f, t.source)
                    if rows is None:
                        path = record_path(args.source, f, t.source)
                        raise Failure(f"{t.rel}:{t.marker_line}: figure {f} has no record "
                                      f"{os.path.relpath(path, args.source)} "
                                      f"(scripts/doc_tables.py update --out DIR writes it)")
                    output.rows[(f, t.source)] = rows
        # Bottom up on each page: a row update inserts moves no table still to do.
        chosen = sorted((t for t in tables if set(t.figures) & set(figures)),
                        key=lambda t: (t.rel, -t.header))
        if not chosen:
            raise Failure(f"no page marks a table of figure(s) {', '.join(figures) or '(none)'}")
        problems, fixed_pages = [], set()
        for t in chosen:
            absent = [f for f in t.figures if (f, t.source) not in output.rows]
            if absent:
                what = "Numbers table" if t.source == "numbers" else "run"
                problems.append(f"{t.rel}:{t.marker_line}: table {t.name}: the output has no "
                                f"{what} of figure {', '.join(absent)}")
                continue
            rows = [r for f in t.figures for r in output.rows[(f, t.source)]]
            if args.command == "update":
                fill_missing_rows(t)
            found = process(t, rows, fix=args.command == "update")
            if args.command == "update":
                fixed_pages.add(t.page)
                for p in found:
                    if "the page says" not in p and "not in the page's table" not in p:
                        problems.append(p)
            else:
                problems += found
        if args.command == "update" and not problems:  # nothing written unless all of it is
            for page in fixed_pages:
                lines = next(t.lines for t in chosen if t.page == page)
                with open(page, "w", encoding="utf-8") as f:
                    f.write("\n".join(lines))
            for figure in figures:
                for kind in ("runs", "numbers"):
                    if (figure, kind) in output.rows and any(
                            figure in t.figures and t.source == kind for t in tables):
                        write_record(args.source, figure, kind, output.rows[(figure, kind)],
                                     used_columns(tables, figure, kind))
        for p in problems:
            print("FAIL:", p)
        print(f"{len(chosen)} table(s) of figure(s) {', '.join(figures) or '(none)'}: "
              f"{'rewritten' if args.command == 'update' else 'checked'}, "
              f"{len(problems)} problem(s)")
        return 1 if problems else 0
    except Failure as e:
        print("doc_tables.py: error:", e, file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
