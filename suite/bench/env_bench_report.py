#!/usr/bin/env python3
"""Markdown table from env_bench JSON: env steps/s per (env, num_envs, threads) beside the bare
mj_step loop, with the two ratios the env layer is judged by (1 thread / bare, 2 / 1 threads).

usage: env_bench_report.py RUN.json [RUN2.json ...]
With several runs, each cell is the median over runs and the ratios show [min-max] across runs.
"""
import json
import re
import statistics
import sys


def load(path):
    with open(path) as f:
        data = json.load(f)
    step, bare = {}, {}
    for b in data["benchmarks"]:
        if b.get("run_type") == "aggregate" and b.get("aggregate_name") != "median":
            continue
        name = b.get("run_name", b["name"])
        m = re.match(r"BM_Env_Step/([^/]+)/num_envs:(\d+)/threads:(\d+)", name)
        if m:
            step[(m[1], int(m[2]), int(m[3]))] = b["items_per_second"]
            continue
        m = re.match(r"BM_Env_BareMjStep/([^/]+)/num_envs:(\d+)", name)
        if m:
            bare[(m[1], int(m[2]))] = b["items_per_second"]
    return step, bare


def main(paths):
    runs = [load(p) for p in paths]
    envs = list(dict.fromkeys(k[0] for k in runs[0][0]))
    many = len(runs) > 1

    def ratio_text(values):
        med = statistics.median(values)
        return f"{med:.2f}" + (f" [{min(values):.2f}-{max(values):.2f}]" if many else "")

    print("| env | num_envs | bare mj_step loop (steps/s) | Step, 1 thread (steps/s) | "
          "1 thread / bare | Step, 2 threads (steps/s) | 2 threads / 1 thread |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for e in envs:
        for n in (1, 8, 64):
            try:
                b = [r[1][(e, n)] for r in runs]
                s1 = [r[0][(e, n, 1)] for r in runs]
                s2 = [r[0][(e, n, 2)] for r in runs]
            except KeyError:
                continue
            eff = [x / y for x, y in zip(s1, b)]
            spd = [x / y for x, y in zip(s2, s1)]
            print(f"| {e} | {n} | {statistics.median(b):,.0f} | {statistics.median(s1):,.0f} | "
                  f"{ratio_text(eff)} | {statistics.median(s2):,.0f} | {ratio_text(spd)} |")


if __name__ == "__main__":
    main(sys.argv[1:])
