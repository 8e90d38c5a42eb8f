#!/usr/bin/env python3
"""Where maze2d-large's final evaluation episodes end, and what the guide pays there.

Reads the committed trajectories.csv of every maze2d-large run of the study (the paper's target,
and maze2d-large-rtg33's) and the dataset file (for how often its steps come near a point).
For each (folder, method), over the final evaluation's episodes of all seeds:
  - episodes ending at the goal (within 0.5 of it);
  - episodes ending off it, standing still (the last step moves the ball less than 0.001) at a
    point that holds less than 0.1% of the dataset's steps within 0.5, and the step from which
    such an episode's ball stays within 0.05 of where it ends;
and, along episode 0 (the only one whose planner targets are recorded), the sigma-normalized xy
distance between the planner's target for t+1 and the ball at t+1, on the steps where the ball
moves (more than 0.01) and on those where it stands (at most 0.001). r_g is minus that distance
over all state dimensions; the xy part is what trajectories.csv holds.
Usage: planner-trace/maze2d_still.py [DATASET]   (default: the dataset cache's file)
"""
import collections
import csv
import glob
import math
import os
import sys

import h5py
import numpy as np

here = os.path.dirname(os.path.abspath(__file__))
study = os.path.dirname(here)
dataset = sys.argv[1] if len(sys.argv) > 1 else os.path.expanduser(
    "~/.cache/afbench/datasets/maze2d-large-sparse-v1.hdf5")
GOAL = (7.2, 9.0)  # the maze2d-large goal cell's centre in observation xy (D4RL)
RARE = 0.1  # percent of the dataset's steps within 0.5 of a point


def main():
    with h5py.File(dataset, "r") as f:
        xy = f["observations"][:, :2]
    sd = xy.std(0) + 1e-6
    open_cells = len(np.unique(np.round(xy).astype(int), axis=0))

    def share(p):  # percent of the dataset's steps within 0.5 of p
        return 100.0 * float((np.hypot(xy[:, 0] - p[0], xy[:, 1] - p[1]) < 0.5).mean())

    print(f"dataset {os.path.basename(dataset)}: {len(xy):,} steps over {open_cells} cells of "
          f"rounded xy ({100.0 / open_cells:.1f}% of the steps per cell on average)\n")
    print("| folder | method | episodes | at the goal | off it | of those, still at a point with "
          f"< {RARE}% of the data | their arrival step (median, range) | episode 0: xy gap moving "
          "| standing |")
    print("|---|---|---:|---:|---:|---:|---|---|---|")
    files = sorted(glob.glob(os.path.join(study, "maze2d-large*", "maze2d-large", "*", "seed-*",
                                          "trajectories.csv")))
    groups = collections.defaultdict(list)
    ends = collections.defaultdict(collections.Counter)  # where the still episodes end
    for path in files:
        folder, _, method, _, _ = os.path.relpath(path, study).split(os.sep)
        groups[(folder, method)].append(path)
    for (folder, method), paths in sorted(groups.items(), key=lambda g: (len(g[0][0]), g[0][1])):
        n = goal = 0
        stuck, gaps = [], []
        for path in paths:
            episodes = collections.defaultdict(list)
            for r in csv.DictReader(open(path)):
                target = (float(r["goal_x"]), float(r["goal_y"])) if r["goal_x"] else None
                episodes[int(r["episode"])].append((float(r["x"]), float(r["y"]), target))
            for e in episodes.values():
                n += 1
                end = e[-1][:2]
                if math.dist(end, GOAL) < 0.5:
                    goal += 1
                    continue
                if math.dist(e[-1][:2], e[-2][:2]) < 0.001 and share(end) < RARE:
                    k = len(e) - 1
                    while k > 0 and math.dist(e[k - 1][:2], end) < 0.05:
                        k -= 1
                    stuck.append(k)
                    ends[(folder, method)][(round(end[0], 1), round(end[1], 1))] += 1
            e0 = episodes[0]
            moving, standing = [], []
            for t in range(len(e0) - 1):
                if e0[t][2] is None:
                    continue
                gap = math.hypot((e0[t][2][0] - e0[t + 1][0]) / sd[0],
                                 (e0[t][2][1] - e0[t + 1][1]) / sd[1])
                step = math.dist(e0[t][:2], e0[t + 1][:2])
                if step > 0.01:
                    moving.append(gap)
                elif step <= 0.001:
                    standing.append(gap)
            gaps.append((moving, standing))

        def span(vals):
            return "—" if not vals else f"{np.median(vals):.0f} ({min(vals)}-{max(vals)})"

        def gap_range(i):
            means = [np.mean(g[i]) for g in gaps if g[i]]
            return "—" if not means else f"{min(means):.4f}-{max(means):.4f}"

        if all(not g[0] and not g[1] for g in gaps):
            gm = gs = "—"
        else:
            gm, gs = gap_range(0), gap_range(1)
        print(f"| {folder} | {method} | {n} | {goal} | {n - goal} | {len(stuck)} | "
              f"{span(stuck)} | {gm} | {gs} |")
    print("\nxy gap: per seed, the mean over episode 0's steps; the range over the seeds.")
    print("\nWhere the still episodes end (xy to 0.1, count, share of the dataset's steps within "
          "0.5):")
    for (folder, method), where in sorted(ends.items(), key=lambda g: (len(g[0][0]), g[0][1])):
        top = ", ".join(f"({x:.1f}, {y:.1f}) {n} ({share((x, y)):.3f}%)"
                        for (x, y), n in where.most_common(4))
        print(f"- {folder} {method}: {top}")

    # what each maze2d-large planner proposes along its trace (planner-trace.csv: a dataset
    # episode and a random walk from the start), as the xy step from the current state
    print("\n| planner trace | path | proposed step (target - state): mean x, y | its sd x, y "
          "| the real step's sd x, y |")
    print("|---|---|---|---|---|")
    traces = glob.glob(os.path.join(here, "maze2d-large*", "planner-trace.csv"))
    for trace in sorted(traces, key=lambda t: (len(t), t)):  # the paper's target first
        paths = collections.defaultdict(list)
        for r in csv.DictReader(open(trace)):
            paths[r["method"]].append(r)
        for method, rows in paths.items():
            rows_t = [r for r in rows if r["goal_x"]]
            prop = np.array([(float(r["goal_x"]) - float(r["x"]), float(r["goal_y"]) - float(r["y"]))
                             for r in rows_t])
            real = np.array([(float(rows[i + 1]["x"]) - float(rows[i]["x"]),
                              float(rows[i + 1]["y"]) - float(rows[i]["y"]))
                             for i in range(len(rows_t))])
            label, _, path = method.rpartition(": ")
            m, sd, rsd = prop.mean(0), prop.std(0), real.std(0)
            print(f"| {label} | {path} | {m[0]:+.4f}, {m[1]:+.4f} | {sd[0]:.4f}, {sd[1]:.4f} "
                  f"| {rsd[0]:.4f}, {rsd[1]:.4f} |")
    # the same for AF-Guide's own episode 0 where its ball stands (paper's target)
    print("\n| folder | seed | where episode 0 ends | proposed step where the ball stands: mean x, y |")
    print("|---|---|---|---|")
    for path in sorted(files, key=lambda f: (len(f), f)):
        folder, _, method, seed, _ = os.path.relpath(path, study).split(os.sep)
        if method != "af-guide":
            continue
        e = [(float(r["x"]), float(r["y"]), float(r["goal_x"]), float(r["goal_y"]))
             for r in csv.DictReader(open(path)) if r["episode"] == "0" and r["goal_x"]]
        still = [i for i in range(len(e) - 1) if math.dist(e[i][:2], e[i + 1][:2]) <= 0.001]
        if not still:
            continue
        d = np.array([(e[i][2] - e[i][0], e[i][3] - e[i][1]) for i in still]).mean(0)
        print(f"| {folder} | {seed[5:]} | ({e[-1][0]:.2f}, {e[-1][1]:.2f}) | {d[0]:+.4f}, {d[1]:+.4f} |")


if __name__ == "__main__":
    main()
