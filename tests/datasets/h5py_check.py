#!/usr/bin/python3
"""h5py side of the dataset round-trip tests (run with Debian's /usr/bin/python3).

  h5py_check.py read FILE N OBS_DIM ACT_DIM
      Asserts that a file afbench wrote looks to h5py like a D4RL file: bool terminals and
      timeouts, float32 arrays, D4RL shapes, the toy values of tests/datasets/test_util.h,
      string metadata, and afbench's N attribute.
  h5py_check.py write FILE N OBS_DIM ACT_DIM VARIANT
      Writes a D4RL-like file the way h5py does for D4RL. VARIANT:
        d4rl     float32 arrays, (N,) bool terminals/timeouts, infos, nested metadata
        replay   float64 arrays (as D4RL's medium-replay), (N, 1) rewards and terminals
        notimeouts  like d4rl, without a timeouts key
  h5py_check.py declare FILE N OBS_DIM ACT_DIM
      Writes a file whose core arrays declare N rows but hold no data (create_dataset with a
      shape and no data), as a damaged or forged header does: a few KB claiming gigabytes.
"""
import sys

import h5py
import numpy as np


def toy(n, obs_dim, act_dim):
    """The toy dataset of tests/datasets/test_util.h (values exact in float32)."""
    i = np.arange(n, dtype=np.float64)[:, None]
    obs = i + 0.25 * np.arange(obs_dim)[None, :]
    act = (np.arange(n) % 7)[:, None] * 0.125 - np.arange(act_dim)[None, :]
    rew = np.arange(n) * 0.5
    term = np.arange(n) % 13 == 12
    tout = (np.arange(n) % 20 == 19) & ~term
    return obs, act, rew, term, tout


def fail(msg):
    print("h5py_check: " + msg)
    sys.exit(1)


def check(cond, msg):
    if not cond:
        fail(msg)


def read(path, n, obs_dim, act_dim):
    obs, act, rew, term, tout = toy(n, obs_dim, act_dim)
    with h5py.File(path, "r") as f:
        for key in ["observations", "actions", "rewards", "terminals", "timeouts"]:
            check(key in f, "missing key " + key)
        check(f["terminals"].dtype == np.bool_, "terminals dtype %s" % f["terminals"].dtype)
        check(f["timeouts"].dtype == np.bool_, "timeouts dtype %s" % f["timeouts"].dtype)
        for key in ["observations", "actions", "rewards"]:
            check(f[key].dtype == np.float32, "%s dtype %s" % (key, f[key].dtype))
        check(f["observations"].shape == (n, obs_dim), "obs shape %s" % (f["observations"].shape,))
        check(f["actions"].shape == (n, act_dim), "act shape %s" % (f["actions"].shape,))
        check(f["rewards"].shape == (n,), "rewards shape %s" % (f["rewards"].shape,))
        check(f["terminals"].shape == (n,), "terminals shape %s" % (f["terminals"].shape,))
        check(np.array_equal(f["observations"][:], obs.astype(np.float32)), "obs values")
        check(np.array_equal(f["actions"][:], act.astype(np.float32)), "act values")
        check(np.array_equal(f["rewards"][:], rew.astype(np.float32)), "reward values")
        check(np.array_equal(f["terminals"][:], term), "terminal values")
        check(np.array_equal(f["timeouts"][:], tout), "timeout values")
        # Storage: chunked, gzip, Fletcher32 on every array.
        for key in ["observations", "actions", "rewards", "terminals", "timeouts"]:
            d = f[key]
            check(d.chunks is not None, key + " not chunked")
            check(d.compression == "gzip", key + " compression %s" % d.compression)
            check(d.fletcher32, key + " has no fletcher32")
        check(int(f.attrs["afbench_num_transitions"]) == n, "N attribute")
        recipe = f["metadata/afbench/recipe"][()]
        recipe = recipe.decode() if isinstance(recipe, bytes) else recipe
        check(recipe == "toy", "recipe %r" % recipe)
        check(int(f["metadata/afbench/seed"][()]) == 7, "seed")
        check("metadata/afbench/version" in f, "no version")
    print("ok")


def write(path, n, obs_dim, act_dim, variant):
    obs, act, rew, term, tout = toy(n, obs_dim, act_dim)
    dtype = np.float64 if variant == "replay" else np.float32
    with h5py.File(path, "w") as f:
        f["observations"] = obs.astype(dtype)
        f["actions"] = act.astype(dtype)
        if variant == "replay":
            f["rewards"] = rew.astype(dtype)[:, None]
            f["terminals"] = term[:, None]
        else:
            f["rewards"] = rew.astype(dtype)
            f["terminals"] = term
        if variant != "notimeouts":
            f["timeouts"] = tout
        f["infos/qpos"] = obs[:, :2].astype(dtype)
        f["infos/qvel"] = obs[:, 2:3].astype(dtype)
        f["metadata/algorithm"] = "SAC"
        f["metadata/iteration"] = np.int32(42)
        f["metadata/policy/fc0/weight"] = np.ones((4, obs_dim), dtype=np.float32)
        f["metadata/policy/nonlinearity"] = np.string_("relu")
    print("ok")


def declare(path, n, obs_dim, act_dim):
    with h5py.File(path, "w") as f:
        f.create_dataset("observations", shape=(n, obs_dim), dtype=np.float32)
        f.create_dataset("actions", shape=(n, act_dim), dtype=np.float32)
        f.create_dataset("rewards", shape=(n,), dtype=np.float32)
        f.create_dataset("terminals", shape=(n,), dtype=np.bool_)
        f.create_dataset("timeouts", shape=(n,), dtype=np.bool_)
    print("ok")


def main():
    mode, path = sys.argv[1], sys.argv[2]
    n, obs_dim, act_dim = (int(x) for x in sys.argv[3:6])
    if mode == "read":
        read(path, n, obs_dim, act_dim)
    elif mode == "write":
        write(path, n, obs_dim, act_dim, sys.argv[6])
    elif mode == "declare":
        declare(path, n, obs_dim, act_dim)
    else:
        fail("unknown mode " + mode)


if __name__ == "__main__":
    main()
