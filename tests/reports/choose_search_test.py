#!/usr/bin/env python3
"""reports/results/planner-quality/choose.py: which AF-Guide[TT] search it picks.

Runs a copy of the script beside made-up plan-quality rows, one scenario per temp folder:
missing rows write nothing; the cheapest search within 10% of the paper's on every task wins;
the 10% bounds hold on both sides (error at most 1.1x, Pearson at least 0.9x); a search outside
on one task is out; with none inside, the paper's search is the choice.
Usage: choose_search_test.py REPO_DIR
"""
import json
import os
import shutil
import subprocess
import sys
import tempfile

repo = sys.argv[1]
script = os.path.join(repo, "reports", "results", "planner-quality", "choose.py")
TASKS = ["halfcheetah-medium", "hopper-medium", "walker2d-medium"]
SEARCHES = "# test\ntt-paper\ntt-mid --tt-beam 8\ntt-cheap --tt-beam 4 --tt-horizon 2\n"
failures = []
count = 0


def scenario(name, rows, want_code, want_choice=None):
    """rows: {search: (error_best, pearson, ms) or {task: (...)}}; a search not given has no
    rows."""
    global count
    count += 1
    d = tempfile.mkdtemp(prefix="choose-")
    try:
        shutil.copy(script, d)
        with open(os.path.join(d, "tt-searches.txt"), "w") as f:
            f.write(SEARCHES)
        for search, v in rows.items():
            for t in TASKS:
                e, p, ms = v[t] if isinstance(v, dict) else v
                with open(os.path.join(d, f"{t}-{search}.json"), "w") as f:
                    json.dump({"task": t, "error_best": e, "pearson_rg_return": p,
                               "ms_per_planned_step": ms, "planner_key": "k", "commit": "c"}, f)
        r = subprocess.run([sys.executable, os.path.join(d, "choose.py")], capture_output=True,
                           text=True)
        choice_path = os.path.join(d, "choice.json")
        if r.returncode != want_code:
            failures.append(f"{name}: exit {r.returncode}, want {want_code}: {r.stderr}")
            return
        if want_choice is None:
            if os.path.exists(choice_path):
                failures.append(f"{name}: wrote choice.json")
            return
        got = json.load(open(choice_path))
        flags = {"tt-paper": "", "tt-mid": "--tt-beam 8", "tt-cheap": "--tt-beam 4 --tt-horizon 2"}
        if got["chosen"] != want_choice or got["flags"] != flags[want_choice]:
            failures.append(f"{name}: chose {got['chosen']} ({got['flags']!r}), want {want_choice}")
    finally:
        shutil.rmtree(d)


paper = (0.50, 0.80, 100.0)
# a search without its rows: nothing chosen yet
scenario("missing", {"tt-paper": paper, "tt-mid": (0.5, 0.8, 10.0)}, 1)
# both cheaper ones inside: the cheapest
scenario("cheapest", {"tt-paper": paper, "tt-mid": (0.52, 0.79, 10.0),
                      "tt-cheap": (0.54, 0.75, 2.0)}, 0, "tt-cheap")
# the bounds themselves are inside (error 1.1x, Pearson 0.9x)
scenario("bounds", {"tt-paper": paper, "tt-mid": (0.52, 0.8, 10.0),
                    "tt-cheap": (0.55, 0.72, 2.0)}, 0, "tt-cheap")
# error just above 1.1x: out
scenario("error out", {"tt-paper": paper, "tt-mid": (0.52, 0.8, 10.0),
                       "tt-cheap": (0.5501, 0.8, 2.0)}, 0, "tt-mid")
# Pearson just below 0.9x: out
scenario("pearson out", {"tt-paper": paper, "tt-mid": (0.52, 0.8, 10.0),
                         "tt-cheap": (0.5, 0.7199, 2.0)}, 0, "tt-mid")
# outside on one task only: out
one_bad = {t: (0.5, 0.8, 2.0) for t in TASKS}
one_bad["hopper-medium"] = (0.7, 0.8, 2.0)
scenario("one task", {"tt-paper": paper, "tt-mid": (0.52, 0.8, 10.0), "tt-cheap": one_bad}, 0,
         "tt-mid")
# none inside: the paper's own search
scenario("none", {"tt-paper": paper, "tt-mid": (0.9, 0.8, 10.0), "tt-cheap": (0.5, 0.1, 2.0)},
         0, "tt-paper")
# a paper search whose correlation is not positive: the bound is its value itself
scenario("negative", {"tt-paper": (0.5, -0.2, 100.0), "tt-mid": (0.5, -0.2, 10.0),
                      "tt-cheap": (0.5, -0.25, 2.0)}, 0, "tt-mid")

for f in failures:
    print("FAIL", f)
print(f"choose_search_test: {count - len(failures)} of {count} scenarios pass")
sys.exit(1 if failures else 0)
