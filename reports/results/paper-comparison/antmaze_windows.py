#!/usr/bin/env python3
"""What AFDT's training windows look like on antmaze-umaze
(reports/results/paper-comparison/README.md).

Splits the dataset into trajectories by D4RL's rule (a trajectory ends at a terminal or a
timeout; an unfinished tail is dropped; facts.md 1.2), then weighs every trajectory the way
AFDT's sampler does (uniform over trajectories; a window starts uniformly inside it) against a
length-weighted sampler (uniform over steps, as the official Decision Transformer samples).
For each it reports where the windows' target steps come from: how far from the goal, and how
fast the ant moves there (|d xy| per step, the planner's target displacement).

usage: antmaze_windows.py DATASET.hdf5 [GOAL_X GOAL_Y]   (default goal: D4RL umaze's eval goal)
"""
import sys

import h5py
import numpy as np

path = sys.argv[1]
goal = np.array([float(sys.argv[2]), float(sys.argv[3])]) if len(sys.argv) > 3 else np.array([0.9004, 8.7632])
with h5py.File(path, "r") as f:
    obs = f["observations"][:, :2].astype(np.float64)
    rew = f["rewards"][:].astype(np.float64)
    term = f["terminals"][:].astype(bool)
    tout = f["timeouts"][:].astype(bool) if "timeouts" in f else np.zeros_like(term)

ends = np.flatnonzero(term | tout)
starts = np.concatenate([[0], ends[:-1] + 1])
lens = ends - starts + 1
rtg0 = np.array([rew[s:e + 1].sum() for s, e in zip(starts, ends)])
n_traj = len(lens)
print(f"{path}: {len(rew):,} steps, {n_traj:,} trajectories (D4RL split), "
      f"{int(lens.sum()):,} steps in them")
for lo, hi in [(1, 1), (2, 5), (6, 20), (21, 100), (101, 1001)]:
    m = (lens >= lo) & (lens <= hi)
    print(f"  length {lo:>3}-{hi:<4}: {m.sum():>6,} trajectories ({100 * m.mean():5.1f}%), "
          f"{int(lens[m].sum()):>9,} steps ({100 * lens[m].sum() / lens.sum():5.1f}%), "
          f"RTG 1 in {100 * (rtg0[m] > 0).mean() if m.any() else 0:5.1f}%")

# Target steps: step t of a trajectory with a next state inside it (t < len - 1).
step_traj = np.repeat(np.arange(n_traj), lens)
idx = np.concatenate([np.arange(s, e + 1) for s, e in zip(starts, ends)])
has_next = np.concatenate([np.arange(l) < l - 1 for l in lens])
t_idx = idx[has_next]
tr = step_traj[has_next]
dxy = np.linalg.norm(obs[t_idx + 1] - obs[t_idx], axis=1)
dist = np.linalg.norm(obs[t_idx] - goal, axis=1)
rtg_pos = rtg0[tr] > 0
# weights of a target step under the two samplers (windows of K steps; a step's chance to be
# in the window is about the same for every step of a trajectory, so per-step weights are:
# uniform over trajectories -> 1 / (targets in its trajectory); uniform over steps -> 1)
targets_per_traj = np.bincount(tr, minlength=n_traj)
w_traj = 1.0 / targets_per_traj[tr]
w_step = np.ones_like(w_traj)
print("\ntarget steps (a next state in the same trajectory):", f"{len(t_idx):,}")
for name, w in [("uniform over trajectories (AFDT's reference sampler)", w_traj),
                ("uniform over steps (length-weighted, official DT)", w_step)]:
    w = w / w.sum()
    near = dist < 2.0
    print(f"  {name}:")
    print(f"    share of targets within 2 of the goal: {100 * w[near].sum():5.1f}%")
    print(f"    share with RTG 1 (the planner's conditioning value): {100 * w[rtg_pos].sum():5.1f}%")
    for label, m in [("all", np.ones_like(near)), ("RTG 1", rtg_pos), ("RTG 1, within 2 of goal", rtg_pos & near),
                     ("RTG 1, farther than 2", rtg_pos & ~near), ("RTG 0", ~rtg_pos)]:
        if w[m].sum() > 0:
            print(f"    mean |d xy| per step, {label:<24}: {np.sum(w[m] * dxy[m]) / w[m].sum():.4f}"
                  f"  (weight {100 * w[m].sum():5.1f}%)")
