#!/usr/bin/env python3
"""Checks a study README's hand-written claims table against the report it quotes.

A study README (reports/results/*/README.md) may sum up its report's claims.md in a table whose
header has the columns "task, budget", "first", "second", "first − second" and "verdict". For
every row, this finds the claims.md rows of that task (a claims.md row names the task, or
"<task> vs <other>") and fails unless one of them holds:
  - the row's difference, "+11.7 [−8.4, +31.9]", as its score (or return) difference;
  - the same kind of verdict (supported, contradicted or not resolved, with the same seed counts
    when the README names them);
  - each side's "mean [low, high]" figure where the README gives one.
A headline marker of the README that tallies the tests ("33 tests: 12 supported, 4
contradicted (...), 17 not resolved") must match claims.md's "Distinct tests" line.
So a figure in the README cannot drift from the report it came from. `ci/test.sh` runs it on
every tracked study README that has such a table.
Usage: ci/claims_table.py [README ...]
"""
import os
import re
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FIGURE = re.compile(r"[+−-]?[\d,]+(?:\.\d+)? \[[+−-]?[\d,.]+, [+−-]?[\d,.]+\]")
SEEDS = re.compile(r"at (\d+) \+ (\d+) seeds")
TALLY = re.compile(r"(\d+) tests: (\d+) supported, (\d+) contradicted.*?, (\d+) not resolved")
DISTINCT = re.compile(r"^Distinct tests [^:]*: (\d+), of which (\d+) supported, (\d+) "
                      r"contradicted, (\d+) not resolved", re.M)


def ascii_minus(text):
    return text.replace("−", "-")


def cells(line):
    return [c.strip() for c in line.strip().strip("|").split("|")]


def verdict_kind(text):
    low = text.lower()
    for kind in ("supported", "contradicted", "not resolved"):
        if kind in low:
            return kind
    return None


def readme_rows(text):
    """(line number, cells) of each row of the README's claims table, or [] without one."""
    lines = text.splitlines()
    out = []
    for i, line in enumerate(lines):
        if not line.startswith("|"):
            continue
        head = cells(line)
        if head[:1] != ["task, budget"] or "first − second" not in head or "verdict" not in head:
            continue
        col = {name: k for k, name in enumerate(head)}
        for j in range(i + 2, len(lines)):
            if not lines[j].startswith("|"):
                break
            row = cells(lines[j])
            out.append((j + 1, {name: row[k] if k < len(row) else "" for name, k in col.items()}))
    return out


def claims_rows(text):
    """task -> list of the claims.md row texts of that task (ASCII minus)."""
    out = {}
    for line in text.splitlines():
        if not line.startswith("| ") or line.startswith("|---"):
            continue
        row = cells(line)
        if len(row) < 6:
            continue
        task = row[0].split(" vs ")[0]
        out.setdefault(task, []).append(ascii_minus(line))
    return out


def check(readme):
    text = open(readme, encoding="utf-8").read()
    rows = readme_rows(text)
    if not rows:
        return []
    claims_path = os.path.join(os.path.dirname(readme), "report", "claims.md")
    if not os.path.exists(claims_path):
        return [f"{readme}: has a claims table but no report/claims.md beside it"]
    claims_text = open(claims_path, encoding="utf-8").read()
    claims = claims_rows(claims_text)
    errors = []
    distinct = DISTINCT.search(claims_text)
    for lineno, line in enumerate(text.splitlines(), 1):
        tally = TALLY.search(line) if line.startswith("<!-- headline:") else None
        if tally and (not distinct or tally.groups() != distinct.groups()):
            errors.append(f"{os.path.relpath(readme, ROOT)}:{lineno}: the tally "
                          f"{tally.group(0)!r} is not claims.md's "
                          f"{distinct.group(0) if distinct else 'Distinct tests line (none)'!r}")
    for lineno, row in rows:
        where = f"{os.path.relpath(readme, ROOT)}:{lineno}"
        task = row["task, budget"].split(",")[0].strip()
        candidates = claims.get(task, [])
        if not candidates:
            errors.append(f"{where}: {task} has no row in {os.path.relpath(claims_path, ROOT)}")
            continue
        diff = ascii_minus(row["first − second"]).strip()
        kind = verdict_kind(row["verdict"])
        seeds = SEEDS.search(row["verdict"])
        wanted = [f"score {diff} ", f"return {diff} "]
        matching = [c for c in candidates if any(w in c for w in wanted)]
        if not matching:
            errors.append(f"{where}: {task}: the difference {row['first − second']} is in no row "
                          f"of claims.md for {task}")
            continue
        if kind:
            matching = [c for c in matching if verdict_kind(c.split("|")[6]) == kind]
            if not matching:
                errors.append(f"{where}: {task}: verdict '{kind}' differs from claims.md's")
                continue
        if seeds:
            tag = f"at {seeds.group(1)} + {seeds.group(2)} seeds"
            if not any(tag in c for c in matching):
                errors.append(f"{where}: {task}: '{tag}' differs from claims.md's seed counts")
                continue
        for side, col in (("first", 3), ("second", 4)):
            figure = FIGURE.search(row[side])
            if not figure:
                continue
            want = ascii_minus(figure.group(0))
            numbers = want.replace(",", "")
            if not any(want in c.split("|")[col] or numbers in c.split("|")[col].replace(",", "")
                       for c in matching):
                errors.append(f"{where}: {task}: the {side} side's {figure.group(0)} is not "
                              f"claims.md's")
    return errors


def main():
    readmes = sys.argv[1:]
    if not readmes:
        files = subprocess.run(["git", "-C", ROOT, "ls-files", "reports/results/*/README.md"],
                               check=True, capture_output=True, text=True).stdout.split()
        readmes = [os.path.join(ROOT, f) for f in files]
    errors, tables = [], 0
    for readme in readmes:
        if readme_rows(open(readme, encoding="utf-8").read()):
            tables += 1
        errors += check(readme)
    for e in errors:
        print(f"claims table: {e}", file=sys.stderr)
    if errors:
        sys.exit(1)
    print(f"claims tables: {tables} README table(s) match their claims.md")


if __name__ == "__main__":
    main()
