#!/usr/bin/python3
"""The shape of the antmaze datasets, read from the files with h5py, beside D4RL's figures.

Usage:
  /usr/bin/python3 reports/antmaze_stats.py [DIR]            every antmaze file found in DIR
  /usr/bin/python3 reports/antmaze_stats.py TASK=FILE ...    the named files

DIR defaults to $AFBENCH_DATA or ~/.cache/afbench/datasets. Prints two Markdown tables.

Trajectories are split as D4RL's sequence_dataset splits them: a trajectory ends at a row whose
terminal or timeout is set. Episodes are the generator's: runs of rows up to a timeout. Per file:
- trajectories, their share of one step, and the D4RL count where TFDS gives one;
- goal rows: rows whose relabelled terminal is set (the next row within 0.5 of the eval goal);
- reach rate: episodes in which the ant came within 0.5 of the eval goal, and the median step of
  the first such row;
- passes: runs of consecutive goal rows, per episode, and their mean length (an ant that parks
  in the goal circle makes one long run, one that passes through makes short ones);
- the trajectory-length distribution.
Every key must have D4RL's dtype and shape, or the script stops naming the key.
"""
import os
import sys

import h5py
import numpy as np

FILES = [
    ("antmaze-umaze", "Ant_maze_u-maze_noisy_multistart_False_multigoal_False_sparse.hdf5"),
    ("antmaze-umaze-diverse", "Ant_maze_u-maze_noisy_multistart_True_multigoal_True_sparse.hdf5"),
    ("antmaze-medium-play", "Ant_maze_big-maze_noisy_multistart_True_multigoal_False_sparse.hdf5"),
    ("antmaze-medium-diverse", "Ant_maze_big-maze_noisy_multistart_True_multigoal_True_sparse.hdf5"),
    ("antmaze-large-play", "Ant_maze_hardest-maze_noisy_multistart_True_multigoal_False_sparse.hdf5"),
    ("antmaze-large-diverse", "Ant_maze_hardest-maze_noisy_multistart_True_multigoal_True_sparse.hdf5"),
]

# D4RL-v0 trajectory counts under the same split (TFDS catalog, d4rl_antmaze; facts.md 2.3)
D4RL_TRAJECTORIES = {"antmaze-umaze": 10154, "antmaze-umaze-diverse": 1154}

# D4RL's antmaze layout: key -> (dtype, trailing shape)
LAYOUT = {"observations": (np.float32, (29,)), "actions": (np.float32, (8,)),
          "rewards": (np.float32, ()), "terminals": (np.bool_, ()), "timeouts": (np.bool_, ()),
          "infos/goal": (np.float32, (2,)), "infos/qpos": (np.float32, (15,)),
          "infos/qvel": (np.float32, (14,))}


def meta(f, key):
    k = "metadata/afbench/" + key
    if k not in f:
        return None
    v = f[k][()]
    return v.decode() if isinstance(v, bytes) else v


def runs_of(mask):
    """(start, length) of each run of True in a boolean array."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1)
    return starts, ends - starts


def stats(task, path):
    with h5py.File(path, "r") as f:
        n = f["observations"].shape[0]
        for key, (dtype, tail) in LAYOUT.items():
            ds = f[key]
            if ds.dtype != dtype or ds.shape != (n,) + tail:
                sys.exit(f"{path}: {key} is {ds.dtype} {ds.shape}, D4RL has {np.dtype(dtype)} "
                         f"{(n,) + tail}")
        xy = f["observations"][:, :2].astype(np.float64)
        timeouts = f["timeouts"][:]
        terminals = f["terminals"][:]
        gx, gy = meta(f, "eval_goal_x"), meta(f, "eval_goal_y")
        after = meta(f, "after_reach") or "one-target"
    # D4RL's split
    ends = np.flatnonzero(terminals | timeouts)
    lengths = np.diff(np.concatenate([[-1], ends]))
    if len(ends) == 0 or ends[-1] != n - 1:
        lengths = np.concatenate([lengths, [n - 1 - (ends[-1] if len(ends) else -1)]])
    # the generator's episodes (to a timeout; the cut last one too)
    ep_ends = np.flatnonzero(timeouts)
    if len(ep_ends) == 0 or ep_ends[-1] != n - 1:
        ep_ends = np.concatenate([ep_ends, [n - 1]])
    ep_starts = np.concatenate([[0], ep_ends[:-1] + 1])
    near = np.linalg.norm(xy - np.array([gx, gy]), axis=1) <= 0.5
    reached, first_steps, passes = 0, [], []
    for s, e in zip(ep_starts, ep_ends):
        hit = np.flatnonzero(near[s:e + 1])
        if len(hit):
            reached += 1
            first_steps.append(int(hit[0]))
        passes.append(len(runs_of(near[s:e + 1])[0]))
    _, run_lengths = runs_of(terminals.astype(bool))
    q = np.percentile(lengths, [10, 50, 90])
    return {
        "task": task, "rows": n, "after": after, "trajectories": len(lengths),
        "d4rl": D4RL_TRAJECTORIES.get(task),
        "single": float((lengths == 1).mean()), "goal_rows": int(terminals.sum()),
        "episodes": len(ep_starts), "reached": reached,
        "first_step": float(np.median(first_steps)) if first_steps else None,
        "passes": float(np.mean(passes)),
        "run": float(run_lengths.mean()) if len(run_lengths) else 0.0,
        "q": q, "max": int(lengths.max()),
        "bins": [int(((lengths >= lo) & (lengths <= hi)).sum())
                 for lo, hi in [(1, 1), (2, 9), (10, 99), (100, 999), (1000, 10**9)]],
    }


def fmt_int(v):
    return "—" if v is None else f"{v:,}"


def main():
    args = sys.argv[1:]
    items = []
    if args and all("=" in a for a in args):
        items = [tuple(a.split("=", 1)) for a in args]
    else:
        d = args[0] if args else os.environ.get(
            "AFBENCH_DATA", os.path.expanduser("~/.cache/afbench/datasets"))
        items = [(t, os.path.join(d, name)) for t, name in FILES
                 if os.path.exists(os.path.join(d, name))]
    rows = [stats(t, p) for t, p in items]
    print("| dataset | after a reach | rows | trajectories (D4RL split) | D4RL-v0 (TFDS) | "
          "ours / D4RL | one-step trajectories | goal rows | episodes reaching the goal | "
          "median first goal step | goal-circle passes per episode | rows per pass |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        ratio = f"{r['trajectories'] / r['d4rl']:.2f}" if r["d4rl"] else "—"
        first = "—" if r["first_step"] is None else f"{r['first_step']:.0f}"
        print(f"| {r['task']} | {r['after']} | {r['rows']:,} | {r['trajectories']:,} | "
              f"{fmt_int(r['d4rl'])} | {ratio} | {100 * r['single']:.1f}% | "
              f"{r['goal_rows']:,} ({100 * r['goal_rows'] / r['rows']:.2f}%) | "
              f"{r['reached']:,} of {r['episodes']:,} ({100 * r['reached'] / r['episodes']:.1f}%) | "
              f"{first} | {r['passes']:.2f} | {r['run']:.1f} |")
    print()
    print("| dataset | after a reach | length p10 / p50 / p90 | longest | "
          "1 | 2-9 | 10-99 | 100-999 | 1000+ |")
    print("|---|---|---|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        q = r["q"]
        b = r["bins"]
        print(f"| {r['task']} | {r['after']} | {q[0]:.0f} / {q[1]:.0f} / {q[2]:.0f} | "
              f"{r['max']:,} | " + " | ".join(f"{v:,}" for v in b) + " |")


if __name__ == "__main__":
    main()
