#!/usr/bin/env python3
"""Two sets of runs of one task side by side, as claims.md states a row: each run's final
normalized score (the mean of its last 3 evaluations at or before the budget), each side's mean
with its 95% Student t interval, and first - second with a 95% Welch t interval. For the runs
`afbench report` keeps apart from the study's report, those with a train setting (`--set`).
Usage: compare.py BUDGET FIRST_SEED_FOLDERS... -- SECOND_SEED_FOLDERS...
  e.g. compare.py 500000 halfcheetah-medium-expert-rtg11900/*/*/seed-* -- \
         halfcheetah-medium-expert/halfcheetah-medium-expert/af-guide/seed-*
"""
import csv
import math
import sys

LAST_K = 3


def final_score(folder, budget):
    scores = []
    with open(f"{folder}/progress.csv", newline="") as f:
        for row in csv.DictReader(f):
            if row["metric"] == "eval/normalized_score" and int(row["env_step"]) <= budget:
                scores.append((int(row["env_step"]), float(row["value"])))
    scores.sort()
    if not scores or scores[-1][0] < budget:
        sys.exit(f"compare.py: {folder} has no evaluation at env step {budget}")
    return sum(v for _, v in scores[-LAST_K:]) / min(LAST_K, len(scores))


def betacf(a, b, x):
    """Continued fraction of the incomplete beta function (Numerical Recipes' Lentz form)."""
    tiny = 1e-300
    c, d = 1.0, 1.0 - (a + b) * x / (a + 1)
    d = 1.0 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 300):
        for num in (m * (b - m) * x / ((a + 2 * m - 1) * (a + 2 * m)),
                    -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1))):
            d = 1.0 + num * d
            d = 1.0 / (d if abs(d) > tiny else tiny)
            c = 1.0 + num / c
            c = c if abs(c) > tiny else tiny
            h *= d * c
        if abs(d * c - 1.0) < 1e-15:
            break
    return h


def t_cdf(t, df):
    x = df / (df + t * t)
    a, b = df / 2.0, 0.5
    front = math.exp(math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) +
                     b * math.log(1 - x))
    ib = front * betacf(a, b, x) / a if x < (a + 1) / (a + b + 2) else \
        1 - front * betacf(b, a, 1 - x) / b
    return 1 - 0.5 * ib if t > 0 else 0.5 * ib


def t_quantile(p, df):
    lo, hi = 0.0, 1000.0
    for _ in range(200):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if t_cdf(mid, df) < p else (lo, mid)
    return (lo + hi) / 2


def mean_var(v):
    m = sum(v) / len(v)
    return m, sum((x - m) ** 2 for x in v) / (len(v) - 1)


def main():
    args = sys.argv[1:]
    if len(args) < 4 or "--" not in args:
        sys.exit(__doc__)
    budget = int(args[0])
    cut = args.index("--")
    sides = [args[1:cut], args[cut + 1:]]
    if min(len(s) for s in sides) < 2:
        sys.exit("compare.py: each side needs 2 or more seeds")
    values = [[final_score(f, budget) for f in side] for side in sides]
    stats = []
    for name, v in zip(("first", "second"), values):
        m, var = mean_var(v)
        h = t_quantile(0.975, len(v) - 1) * math.sqrt(var / len(v))
        stats.append((m, var, len(v)))
        print(f"{name}: {', '.join(f'{x:.1f}' for x in v)}; mean {m:.1f} "
              f"[{m - h:.1f}, {m + h:.1f}] ({len(v)} seeds)")
    (m1, v1, n1), (m2, v2, n2) = stats
    se2 = v1 / n1 + v2 / n2
    df = se2 ** 2 / ((v1 / n1) ** 2 / (n1 - 1) + (v2 / n2) ** 2 / (n2 - 1))
    h = t_quantile(0.975, df) * math.sqrt(se2)
    print(f"first - second: {m1 - m2:+.1f} [{m1 - m2 - h:+.1f}, {m1 - m2 + h:+.1f}] "
          f"(Welch t, df {df:.1f})")


if __name__ == "__main__":
    main()
