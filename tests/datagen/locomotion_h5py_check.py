#!/usr/bin/python3
"""h5py side of the locomotion dataset tests (run with Debian's /usr/bin/python3).

  locomotion_h5py_check.py FILE N OBS_DIM ACT_DIM NQ NV [policy]
      Asserts D4RL's gym-mujoco v2 layout: float32 observations, next_observations, actions,
      rewards, infos/qpos, infos/qvel with D4RL's shapes; bool terminals and timeouts that never
      both hold; next_observations[i] == observations[i + 1] inside every episode; string
      metadata/algorithm "SAC"; with "policy", metadata/policy/fc0/weight (256, OBS_DIM) and
      last_fc/weight (ACT_DIM, 256) as rlkit stores them.
"""
import sys

import h5py
import numpy as np


def check(cond, msg):
    if not cond:
        print("locomotion_h5py_check: " + msg)
        sys.exit(1)


def main():
    path = sys.argv[1]
    n, obs_dim, act_dim, nq, nv = (int(x) for x in sys.argv[2:7])
    policy = len(sys.argv) > 7 and sys.argv[7] == "policy"
    with h5py.File(path, "r") as f:
        shapes = {"observations": (n, obs_dim), "next_observations": (n, obs_dim),
                  "actions": (n, act_dim), "rewards": (n,), "infos/qpos": (n, nq),
                  "infos/qvel": (n, nv)}
        for key, shape in shapes.items():
            check(key in f, "missing key " + key)
            check(f[key].dtype == np.float32, "%s dtype %s" % (key, f[key].dtype))
            check(f[key].shape == shape, "%s shape %s, want %s" % (key, f[key].shape, shape))
        for key in ["terminals", "timeouts"]:
            check(key in f, "missing key " + key)
            check(f[key].dtype == np.bool_, "%s dtype %s" % (key, f[key].dtype))
            check(f[key].shape == (n,), "%s shape %s" % (key, f[key].shape))
        term, tout = f["terminals"][:], f["timeouts"][:]
        check(not np.any(term & tout), "a step is both terminal and timeout")
        obs, nxt = f["observations"][:], f["next_observations"][:]
        inside = ~(term | tout)[:-1]
        check(np.array_equal(nxt[:-1][inside], obs[1:][inside]),
              "next_observations[i] != observations[i + 1] inside an episode")
        check(np.all(np.abs(f["actions"][:]) <= 1.0), "actions outside [-1, 1]")
        alg = f["metadata/algorithm"][()]
        alg = alg.decode() if isinstance(alg, bytes) else str(alg)
        check(alg == "SAC", "metadata/algorithm is %r" % alg)
        if policy:
            check(f["metadata/policy/fc0/weight"].shape == (256, obs_dim), "fc0 weight shape")
            check(f["metadata/policy/last_fc/weight"].shape == (act_dim, 256), "last_fc shape")
            check(f["metadata/policy/last_fc_log_std/bias"].shape == (act_dim,), "log_std bias")
    print("ok")


if __name__ == "__main__":
    main()
