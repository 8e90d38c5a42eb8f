#!/usr/bin/env python3
"""The AF-Guide[TT] search for the ablation: the cheapest of tt-searches.txt whose plan quality
is within 10% of the paper's search (the file's first line) on every task.

Within 10% on a task means both (ratios rounded to 6 decimals, so a figure at a bound is in)
  - error on the best 10% of held-out trajectories at most 1.1 times the paper search's, and
  - Pearson correlation of r_g with return at least 0.9 times the paper search's
    (when the paper search's is positive; otherwise at least the paper search's).
Cost is the mean over the tasks of ms per planned step. The paper's search qualifies by
definition, so there is always a choice. Writes choice.json beside this file and prints it;
exits 1 (writing nothing) while a task lacks a row of any search.
"""
import json
import os
import sys

here = os.path.dirname(os.path.abspath(__file__))
TASKS = ["halfcheetah-medium", "hopper-medium", "walker2d-medium"]
TOLERANCE = 0.10


def searches():
    out = []
    with open(os.path.join(here, "tt-searches.txt")) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            name, _, flags = line.strip().partition(" ")
            out.append((name, flags.strip()))
    return out


def within(row, paper):
    # ratios rounded to 6 decimals, so that a figure exactly at a bound counts as inside it
    if round(row["error_best"] / paper["error_best"], 6) > 1 + TOLERANCE:
        return False
    p = paper["pearson_rg_return"]
    if p > 0:
        return round(row["pearson_rg_return"] / p, 6) >= 1 - TOLERANCE
    return round(row["pearson_rg_return"] - p, 6) >= 0


def main():
    found = searches()
    rows, missing = {}, []
    for name, _ in found:
        for task in TASKS:
            path = os.path.join(here, f"{task}-{name}.json")
            if not os.path.exists(path):
                missing.append(os.path.basename(path))
                continue
            rows[(name, task)] = json.load(open(path))
    if missing:
        print("choose.py: not yet: no " + ", ".join(missing) + " (run.sh makes them)",
              file=sys.stderr)
        return 1
    paper_name = found[0][0]
    table = []
    for name, flags in found:
        per = {t: rows[(name, t)] for t in TASKS}
        ok = all(within(per[t], rows[(paper_name, t)]) for t in TASKS)
        cost = sum(per[t]["ms_per_planned_step"] for t in TASKS) / len(TASKS)
        table.append({"name": name, "flags": flags, "within_10_percent": ok,
                      "mean_ms_per_planned_step": cost,
                      "per_task": {t: {k: per[t][k] for k in
                                       ("error_best", "pearson_rg_return", "ms_per_planned_step",
                                        "planner_key", "commit")} for t in TASKS}})
    chosen = min((r for r in table if r["within_10_percent"]),
                 key=lambda r: r["mean_ms_per_planned_step"])
    out = {"chosen": chosen["name"], "flags": chosen["flags"], "paper": paper_name,
           "rule": "cheapest (mean ms per planned step) whose error on the best 10% is at most "
                   "1.1 times the paper search's and whose r_g-return Pearson is at least 0.9 "
                   "times it, on each of " + ", ".join(TASKS),
           "searches": table}
    with open(os.path.join(here, "choice.json"), "w") as f:
        json.dump(out, f, indent=2)
        f.write("\n")
    for r in table:
        print(f"{r['name']:>14}: {'within' if r['within_10_percent'] else 'outside'} 10%, "
              f"{r['mean_ms_per_planned_step']:.2f} ms per planned step")
    print(f"chosen: {chosen['name']} ({chosen['flags'] or 'the paper preset'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
