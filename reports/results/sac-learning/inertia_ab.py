#!/usr/bin/python3
"""Summarises reports/results/sac-learning/runs-inertia/ (made by run_inertia_ab.sh) as Markdown:
per arm (exact, legacy) and seed the evaluation return at 100k, the mean of the last three
evaluations (90k-100k), the best evaluation and the first step reaching 1500; then per arm the
mean ± std over seeds and a Welch t statistic for legacy - exact.
  /usr/bin/python3 reports/results/sac-learning/inertia_ab.py
"""
import csv
import glob
import math
import os
import statistics

root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "runs-inertia")


def curve(path):
    with open(path) as f:
        rows = [r for r in csv.DictReader(f) if r["metric"] == "eval/return"]
    return [(int(r["env_step"]), float(r["value"])) for r in rows]


arms = {}
for arm in ("exact", "legacy"):
    for d in sorted(glob.glob(os.path.join(root, arm, "hopper", "sac", "seed-*"))):
        c = curve(os.path.join(d, "progress.csv"))
        if not c or c[-1][0] != 100000:
            continue  # unfinished
        seed = int(d.rsplit("-", 1)[1])
        first = next((s for s, v in c if v >= 1500), None)
        arms.setdefault(arm, []).append(
            dict(seed=seed, final=c[-1][1], last3=statistics.mean(v for _, v in c[-3:]),
                 best=max(v for _, v in c), first=first))

print("| capsule inertia | seed | return at 100k | mean of 90k-100k | best evaluation | first >= 1500 |")
print("|---|---:|---:|---:|---:|---:|")
for arm, runs in arms.items():
    for r in runs:
        first = f"{r['first'] // 1000}k" if r["first"] else "never"
        print(f"| {arm} | {r['seed']} | {r['final']:.0f} | {r['last3']:.0f} | {r['best']:.0f} | {first} |")
print()
print("| capsule inertia | seeds | return at 100k | mean of 90k-100k | seeds reaching 1500 by 100k |")
print("|---|---:|---:|---:|---:|")
stats = {}
for arm, runs in arms.items():
    f = [r["final"] for r in runs]
    l3 = [r["last3"] for r in runs]
    sd = lambda x: statistics.stdev(x) if len(x) > 1 else 0.0
    stats[arm] = l3
    reached = sum(1 for r in runs if r["first"])
    print(f"| {arm} | {len(runs)} | {statistics.mean(f):.0f} ± {sd(f):.0f} | "
          f"{statistics.mean(l3):.0f} ± {sd(l3):.0f} | {reached} of {len(runs)} |")
if len(stats.get("exact", [])) > 1 and len(stats.get("legacy", [])) > 1:
    a, b = stats["legacy"], stats["exact"]
    t = (statistics.mean(a) - statistics.mean(b)) / math.sqrt(
        statistics.variance(a) / len(a) + statistics.variance(b) / len(b))
    print()
    print(f"Welch t (legacy - exact, mean of 90k-100k): {t:.2f}")
