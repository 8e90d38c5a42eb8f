#!/usr/bin/env python3
"""The README's table: one row per planner eval JSON of this folder."""
import glob
import json
import os

here = os.path.dirname(os.path.abspath(__file__))
rows = []
for path in sorted(glob.glob(os.path.join(here, "*.json"))):
    j = json.load(open(path))
    if "task" in j:  # not choice.json (choose.py)
        rows.append(j)
print("| task | setting | checkpoint | held-out trajectories | planned steps | error, best 10% "
      "| error, all | r_g vs return: Pearson | Spearman | ms per planned step | commit | planner key |")
print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|---|")
for j in rows:
    def f(key, fmt="{:.3f}"):
        v = j.get(key)
        return "—" if v is None else fmt.format(v)
    print(f"| {j['task']} | {j['setting']} | {j['checkpoint_update']} | {j['trajectories']} "
          f"| {j['planned_steps']:,} | {f('error_best')} | {f('error_all')} "
          f"| {f('pearson_rg_return')} | {f('spearman_rg_return')} "
          f"| {f('ms_per_planned_step', '{:.3f}')} | {j.get('commit', '—')} | {j['planner_key']} |")
