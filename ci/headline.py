#!/usr/bin/env python3
"""The README's headline table, generated from the reports that hold the figures.

Each figure lives in the report (or study README) that measured it, as one marker line:
    <!-- headline: ORDER | FIGURE | VALUE | SOURCE -->
ORDER sorts the rows; SOURCE is markdown (links are relative to that report, as in its text).
This script collects every marker of the tracked reports/**.md files and writes the table between
'<!-- headline table -->' and '<!-- /headline table -->' in README.md, links made relative to
the repository root. `--check` only compares and fails if README.md differs (ci/test.sh runs it).
"""
import os
import re
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MARKER = re.compile(r"<!-- headline: *(\d+) *\| *(.+?) *\| *(.+?) *\| *(.+?) *-->")
LINK = re.compile(r"\]\(([^)#][^)]*)\)")
BEGIN, END = "<!-- headline table -->", "<!-- /headline table -->"


def rows():
    files = subprocess.run(["git", "-C", ROOT, "ls-files", "reports/*.md", "reports/**/*.md"],
                           check=True, capture_output=True, text=True).stdout.split()
    out = []
    for rel in sorted(set(files)):
        with open(os.path.join(ROOT, rel), encoding="utf-8") as f:
            for lineno, line in enumerate(f, 1):
                m = MARKER.search(line)
                if not m:
                    continue
                here = os.path.dirname(rel)

                def rebase(link):
                    target = link.group(1)
                    if re.match(r"[a-z]+:", target):
                        return link.group(0)
                    return "](" + os.path.normpath(os.path.join(here, target)) + ")"

                out.append((int(m.group(1)), m.group(2), m.group(3), LINK.sub(rebase, m.group(4)),
                            f"{rel}:{lineno}"))
    out.sort()
    for a, b in zip(out, out[1:]):
        if a[0] == b[0]:
            sys.exit(f"headline: order {a[0]} used twice ({a[4]} and {b[4]})")
    return out


def table():
    lines = ["| figure | value | from |", "|---|---|---|"]
    lines += [f"| {figure} | {value} | {source} |" for _, figure, value, source, _ in rows()]
    return "\n".join(lines)


def main():
    readme = os.path.join(ROOT, "README.md")
    text = open(readme, encoding="utf-8").read()
    if text.count(BEGIN) != 1 or text.count(END) != 1:
        sys.exit(f"headline: README.md needs one '{BEGIN}' and one '{END}'")
    head, rest = text.split(BEGIN)
    _, tail = rest.split(END)
    new = f"{head}{BEGIN}\n{table()}\n{END}{tail}"
    if "--check" in sys.argv[1:]:
        if new != text:
            sys.exit("headline: README.md's headline table differs from the reports' markers; "
                     "ci/headline.py rewrites it")
        print(f"headline: README.md's table matches the {len(rows())} markers of reports/")
        return
    with open(readme, "w", encoding="utf-8") as f:
        f.write(new)


if __name__ == "__main__":
    main()
