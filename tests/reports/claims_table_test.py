#!/usr/bin/env python3
"""ci/claims_table.py: a study README's claims table against its report's claims.md.

Writes a made-up claims.md and README per scenario in a temp folder: a table that matches
passes; a changed difference, a changed side's figure, another verdict and other seed counts
each fail, naming the README line; a README without such a table passes; a headline tally
must match claims.md's "Distinct tests" line.
Usage: claims_table_test.py REPO_DIR
"""
import os
import shutil
import subprocess
import sys
import tempfile

repo = sys.argv[1]
script = os.path.join(repo, "ci", "claims_table.py")
CLAIMS = """# claims

Distinct tests (a row two claims share counted once): 2, of which 0 supported, 1 contradicted, 1 not resolved, 0 short of the budget.

| task | test | first | second | first − second [95% t interval] | verdict | paper | protocol |
|---|---|---|---|---|---|---|---|
| hopper-medium | final at 500k: AF-Guide ahead of SAC | AF-Guide: return 1618.0 [400.0, 2836.0] · score 50.4 [12.5, 88.2] (4 seeds) | SAC: return 1317.0 [420.0, 2214.0] · score 41.1 [12.9, 69.3] (4 seeds) | score +9.2 [-27.8, +46.3] · return +301.0 [-903.3, +1505.4] | *not resolved at 4 + 4 seeds* | paper: similar | preset paper |
| maze2d-large vs maze2d-medium | final at 500k: AF-Guide ahead of SAC | AF-Guide: return 97.5 [1.0, 200.0] · score 34.0 [-43.4, 111.3] (4 seeds) | SAC: return 473.8 [300.0, 600.0] · score 174.8 [123.8, 225.7] (4 seeds) | score -140.8 [-214.8, -66.8] · return -376.3 [-574.2, -178.5] | **contradicted** | paper: similar | preset paper |
"""
HEAD = """# study

| task, budget | claim | first | second | first − second | verdict | the paper |
|---|---|---|---|---|---|---|
"""
ROW_H = ("| hopper-medium, 500k | 3: AF-Guide similar | AF-Guide 50.4 [12.5, 88.2] (4; 1,618) | "
         "SAC 41.1 [12.9, 69.3] (4; 1,317) | +9.2 [−27.8, +46.3] | *not resolved at 4 + 4 seeds* "
         "| similar |\n")
ROW_M = ("| maze2d-large, 500k | 3: AF-Guide similar | AF-Guide 34.0 [−43.4, 111.3] (4) | SAC 174.8 "
         "| −140.8 [−214.8, −66.8] | **contradicted** | similar |\n")
failures = []


def scenario(name, readme, want_code, want_text=None):
    d = tempfile.mkdtemp(prefix="claims-table-")
    os.makedirs(os.path.join(d, "report"))
    with open(os.path.join(d, "report", "claims.md"), "w") as f:
        f.write(CLAIMS)
    path = os.path.join(d, "README.md")
    with open(path, "w") as f:
        f.write(readme)
    try:
        r = subprocess.run(["/usr/bin/python3", script, path], capture_output=True, text=True)
    finally:
        shutil.rmtree(d)
    if r.returncode != want_code:
        failures.append(f"{name}: exit {r.returncode}, want {want_code}: {r.stderr.strip()}")
    elif want_text and want_text not in r.stderr:
        failures.append(f"{name}: stderr lacks '{want_text}': {r.stderr.strip()}")


scenario("matching table", HEAD + ROW_H + ROW_M, 0)
scenario("no table", "# study\n\nNo claims here.\n", 0)
scenario("changed difference", HEAD + ROW_H.replace("+9.2 [", "+9.3 [") + ROW_M, 1,
         "README.md:5: hopper-medium: the difference +9.3")
scenario("changed first side", HEAD + ROW_H + ROW_M.replace("34.0 [", "35.0 ["), 1,
         "README.md:6: maze2d-large: the first side's 35.0")
scenario("changed second side", HEAD + ROW_H.replace("41.1 [12.9", "41.1 [12.8") + ROW_M, 1,
         "the second side's 41.1 [12.8, 69.3]")
scenario("other verdict", HEAD + ROW_H + ROW_M.replace("**contradicted**", "**supported**"), 1,
         "verdict 'supported' differs")
scenario("other seed counts", HEAD + ROW_H.replace("at 4 + 4 seeds", "at 4 + 5 seeds") + ROW_M,
         1, "'at 4 + 5 seeds' differs")
TALLY = "<!-- headline: 9 | claims | 2 tests: 0 supported, 1 contradicted (maze), 1 not resolved | x -->\n"
scenario("matching tally", HEAD + ROW_H + ROW_M + "\n" + TALLY, 0)
scenario("other tally", HEAD + ROW_H + ROW_M + "\n" + TALLY.replace("1 not resolved", "2 not resolved"),
         1, "README.md:8: the tally '2 tests: 0 supported, 1 contradicted (maze), 2 not resolved'")
scenario("task without rows", HEAD + ROW_H.replace("hopper-medium, 500k", "hopper-expert, 500k"),
         1, "hopper-expert has no row")

for f in failures:
    print("FAIL", f)
print(f"{10 - len(failures)} of 10 scenarios as expected")
sys.exit(1 if failures else 0)
