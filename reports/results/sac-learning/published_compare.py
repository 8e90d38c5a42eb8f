#!/usr/bin/python3
"""Compares afbench's SAC curves in reports/results/sac-learning/ with published SAC curves
(published/sac-curves.csv: per-seed evaluation returns read from two public repositories; the
repo, path and commit of every value are in the file). Prints Markdown:
  1. per group, the mean ± std over seeds of the evaluation return at 50k-100k env steps;
  2. per seed-level statistic (return at 100k; mean of the 80k, 90k and 100k evaluations), the
     pooled afbench runs against the pooled published runs of the same settings family, with a
     Welch t statistic and its degrees of freedom.
  /usr/bin/python3 reports/results/sac-learning/published_compare.py
"""
import csv
import glob
import math
import os
import statistics

HERE = os.path.dirname(os.path.abspath(__file__))
STEPS = [50000, 60000, 70000, 80000, 90000, 100000]
WINDOW = [80000, 90000, 100000]


def our_curve(path):
    with open(path) as f:
        rows = [r for r in csv.DictReader(f) if r["metric"] == "eval/return"]
    return {int(r["env_step"]): float(r["value"]) for r in rows}


def our_group(pattern):
    curves = []
    for d in sorted(glob.glob(os.path.join(HERE, pattern))):
        c = our_curve(os.path.join(d, "progress.csv"))
        if c.get(100000) is not None:
            curves.append(c)
    return curves


published = {}
with open(os.path.join(HERE, "published", "sac-curves.csv")) as f:
    for r in csv.DictReader(f):
        key = (r["source"], r["env"], r["version"])
        published.setdefault(key, {}).setdefault(int(r["seed"]), {})[int(r["env_step"])] = float(
            r["eval_return"])


def pub_group(source, env, version):
    return list(published[(source, env, version)].values())


# (label, settings, curves)
groups = {
    "hopper": [
        ("afbench, runs/ (Eigen build)", "SB3 defaults, learning_starts 100", our_group("runs/hopper/sac/seed-*")),
        ("afbench, runs-inertia/exact", "SB3 defaults, learning_starts 100", our_group("runs-inertia/exact/hopper/sac/seed-*")),
        ("afbench, runs-inertia/legacy", "same, MuJoCo-2.0 capsule inertia", our_group("runs-inertia/legacy/hopper/sac/seed-*")),
        ("afbench, runs-ls10k", "SB3 defaults, learning_starts 10k", our_group("runs-ls10k/hopper/sac/seed-*")),
        ("jrlzoo, Hopper-v2", "JAX; lr 3e-4, target entropy -dim(A)/2, orthogonal init, 10k random steps", pub_group("jrlzoo", "hopper", "v2")),
        ("jrlzoo, Hopper-v4", "JAX; lr 3e-4, target entropy -dim(A)/2, orthogonal init, 10k random steps", pub_group("jrlzoo", "hopper", "v4")),
        ("tianshou, Hopper-v3", "lr 1e-3, 10k random steps", pub_group("tianshou", "hopper", "v3")),
        ("afbench, runs-te/ls10k-te1.5", "SB3 defaults but jrlzoo's target entropy -dim(A)/2, learning_starts 10k", our_group("runs-te/ls10k-te1.5/hopper/sac/seed-*")),
        ("afbench, runs-te/ls10k-te1.5-orth", "as above, and orthogonal init", our_group("runs-te/ls10k-te1.5-orth/hopper/sac/seed-*")),
    ],
    "halfcheetah": [
        ("afbench, runs/ (Eigen build)", "SB3 defaults, learning_starts 100", our_group("runs/halfcheetah/sac/seed-*")),
        ("afbench, runs-hc/ls100", "SB3 defaults, learning_starts 100", our_group("runs-hc/ls100/halfcheetah/sac/seed-*")),
        ("afbench, runs-hc/ls10000", "SB3 defaults, learning_starts 10k", our_group("runs-hc/ls10000/halfcheetah/sac/seed-*")),
        ("jrlzoo, HalfCheetah-v2", "JAX; lr 3e-4, target entropy -dim(A)/2, orthogonal init, 10k random steps", pub_group("jrlzoo", "halfcheetah", "v2")),
        ("jrlzoo, HalfCheetah-v4", "JAX; lr 3e-4, target entropy -dim(A)/2, orthogonal init, 10k random steps", pub_group("jrlzoo", "halfcheetah", "v4")),
        ("tianshou, HalfCheetah-v3", "lr 1e-3, 10k random steps", pub_group("tianshou", "halfcheetah", "v3")),
    ],
}


def mean_sd(x):
    return statistics.mean(x), (statistics.stdev(x) if len(x) > 1 else 0.0)


def welch(a, b):
    ma, sa = mean_sd(a)
    mb, sb = mean_sd(b)
    va, vb = sa * sa / len(a), sb * sb / len(b)
    t = (ma - mb) / math.sqrt(va + vb)
    df = (va + vb) ** 2 / (va * va / (len(a) - 1) + vb * vb / (len(b) - 1))
    return t, df


for env, rows in groups.items():
    print(f"### {env}: evaluation return, mean ± std over seeds\n")
    print("| group | settings | seeds | " + " | ".join(f"{s // 1000}k" for s in STEPS) + " |")
    print("|---|---|---:|" + "---:|" * len(STEPS))
    for label, settings, curves in rows:
        if not curves:
            continue  # no finished run yet
        cells = []
        for s in STEPS:
            v = [c[s] for c in curves if s in c]
            m, sd = mean_sd(v)
            cells.append(f"{m:.0f} ± {sd:.0f}")
        print(f"| {label} | {settings} | {len(curves)} | " + " | ".join(cells) + " |")
    print()

print("### Pooled comparison (Welch t; |t| < 2 means no difference this sample can show)\n")
print("| env | afbench runs | statistic | afbench | jrlzoo (v2 + v4) | Welch t (df) |")
print("|---|---|---|---|---|---|")
# (env, label, afbench group indices, jrlzoo group indices)
# (env, label, afbench groups, jrlzoo groups), groups named by their table label
JRLZOO = {"hopper": ["jrlzoo, Hopper-v2", "jrlzoo, Hopper-v4"],
          "halfcheetah": ["jrlzoo, HalfCheetah-v2", "jrlzoo, HalfCheetah-v4"]}
pairs = (("hopper", "jrlzoo's warm-up, entropy target and init", ["afbench, runs-te/ls10k-te1.5-orth"]),
         ("hopper", "jrlzoo's warm-up and entropy target", ["afbench, runs-te/ls10k-te1.5"]),
         ("hopper", "jrlzoo's warm-up (learning_starts 10k)", ["afbench, runs-ls10k"]),
         ("hopper", "SB3 defaults, learning_starts 100 or 10k",
          ["afbench, runs/ (Eigen build)", "afbench, runs-inertia/exact", "afbench, runs-inertia/legacy",
           "afbench, runs-ls10k"]),
         ("halfcheetah", "jrlzoo's warm-up (learning_starts 10k)", ["afbench, runs-hc/ls10000"]),
         ("halfcheetah", "SB3 defaults, learning_starts 100",
          ["afbench, runs/ (Eigen build)", "afbench, runs-hc/ls100"]))


def pick(env, labels):
    by_label = {label: curves for label, _, curves in groups[env]}
    return [c for label in labels for c in by_label[label]]


for env, label, ours_labels in pairs:
    ours, theirs = pick(env, ours_labels), pick(env, JRLZOO[env])
    if len(ours) < 2:
        continue  # not enough finished runs yet
    for name, stat in (("return at 100k", lambda c: c[100000]),
                       ("mean of 80k, 90k, 100k", lambda c: statistics.mean(c[s] for s in WINDOW))):
        a = [stat(c) for c in ours]
        b = [stat(c) for c in theirs]
        (ma, sa), (mb, sb) = mean_sd(a), mean_sd(b)
        t, df = welch(a, b)
        print(f"| {env} | {label} | {name} | {ma:.0f} ± {sa:.0f} (n = {len(a)}) | {mb:.0f} ± {sb:.0f} "
              f"(n = {len(b)}) | {t:.2f} ({df:.1f}) |")
