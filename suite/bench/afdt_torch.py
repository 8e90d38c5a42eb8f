#!/usr/bin/python3
"""PyTorch peer of planner_bench: the same AFDT (min-DT post-LN blocks, 128 wide, 1 head, K 20,
state dim 17, 4096-entry timestep table, dropout 0.1) timed the way the reference uses it.

  train step: batch 64, L1 on the Δ-state from the RTG tokens, AdamW(1e-4, wd 1e-4), clip 0.25
  planning:   recompute the whole window (2K tokens) per call, as the reference combinator does
              (N = 1), plus batched recomputation at N = 8 and 64

Run with the thread count and malloc settings of the C++ side, e.g.
  OMP_NUM_THREADS=2 MALLOC_MMAP_THRESHOLD_=33554432 MALLOC_TRIM_THRESHOLD_=17179869184 \
  MALLOC_TOP_PAD_=268435456 /usr/bin/python3 suite/bench/afdt_torch.py --threads 2 --json out.json
"""
import argparse
import json
import math
import time

import torch
import torch.nn as nn
import torch.nn.functional as F


class MaskedCausalAttention(nn.Module):
    def __init__(self, h_dim, max_T, n_heads, drop_p):
        super().__init__()
        self.n_heads = n_heads
        self.q_net = nn.Linear(h_dim, h_dim)
        self.k_net = nn.Linear(h_dim, h_dim)
        self.v_net = nn.Linear(h_dim, h_dim)
        self.proj_net = nn.Linear(h_dim, h_dim)
        self.att_drop = nn.Dropout(drop_p)
        self.proj_drop = nn.Dropout(drop_p)
        self.register_buffer("mask", torch.tril(torch.ones(max_T, max_T)).view(1, 1, max_T, max_T))

    def forward(self, x):
        B, T, C = x.shape
        N, D = self.n_heads, C // self.n_heads
        q = self.q_net(x).view(B, T, N, D).transpose(1, 2)
        k = self.k_net(x).view(B, T, N, D).transpose(1, 2)
        v = self.v_net(x).view(B, T, N, D).transpose(1, 2)
        w = q @ k.transpose(2, 3) / math.sqrt(D)
        w = w.masked_fill(self.mask[..., :T, :T] == 0, float("-inf"))
        w = self.att_drop(F.softmax(w, dim=-1))
        a = (w @ v).transpose(1, 2).contiguous().view(B, T, N * D)
        return self.proj_drop(self.proj_net(a))


class Block(nn.Module):
    def __init__(self, h_dim, max_T, n_heads, drop_p):
        super().__init__()
        self.attention = MaskedCausalAttention(h_dim, max_T, n_heads, drop_p)
        self.mlp = nn.Sequential(nn.Linear(h_dim, 4 * h_dim), nn.GELU(),
                                 nn.Linear(4 * h_dim, h_dim), nn.Dropout(drop_p))
        self.ln1 = nn.LayerNorm(h_dim)
        self.ln2 = nn.LayerNorm(h_dim)

    def forward(self, x):
        x = self.ln1(x + self.attention(x))  # post-LN, as min-DT / AFDT
        return self.ln2(x + self.mlp(x))


class Afdt(nn.Module):
    def __init__(self, state_dim, n_blocks=3, h_dim=128, context_len=20, n_heads=1, drop_p=0.1,
                 max_timestep=4096):
        super().__init__()
        self.h_dim = h_dim
        self.transformer = nn.Sequential(
            *[Block(h_dim, 3 * context_len, n_heads, drop_p) for _ in range(n_blocks)])
        self.embed_ln = nn.LayerNorm(h_dim)
        self.embed_timestep = nn.Embedding(max_timestep, h_dim)
        self.embed_rtg = nn.Linear(1, h_dim)
        self.embed_state = nn.Linear(state_dim, h_dim)
        self.predict_state = nn.Linear(h_dim, state_dim)

    def forward(self, timesteps, states, rtg):
        B, T, _ = states.shape
        te = self.embed_timestep(timesteps)
        s = self.embed_state(states) + te
        r = self.embed_rtg(rtg) + te
        h = torch.stack((s, r), dim=1).permute(0, 2, 1, 3).reshape(B, 2 * T, self.h_dim)
        h = self.transformer(self.embed_ln(h))
        h = h.reshape(B, T, 2, self.h_dim).permute(0, 2, 1, 3)
        return self.predict_state(h[:, 1])  # from the RTG tokens


def time_loop(fn, min_seconds, warmup=3):
    """Seconds per call of fn over at least min_seconds after `warmup` calls, and the calls timed
    (aftt_torch.py uses it too)."""
    for _ in range(warmup):
        fn()
    n, t0 = 0, time.perf_counter()
    while True:
        fn()
        n += 1
        dt = time.perf_counter() - t0
        if dt >= min_seconds:
            return dt / n, n


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--blocks", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--json", default="")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(0)
    D, K, B = 17, 20, 64
    out = {"torch": torch.__version__, "threads": a.threads, "blocks": a.blocks,
           "blas": "openblas" if "openblas" in torch.__config__.show().lower() else "other"}

    # training step
    model = Afdt(D, n_blocks=a.blocks)
    opt = torch.optim.AdamW(model.parameters(), lr=1e-4, weight_decay=1e-4)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda s: min((s + 1) / 10000, 1))
    ts = torch.randint(0, 1000, (B, K))
    states = torch.randn(B, K, D)
    rtg = torch.randn(B, K, 1)
    mask = torch.ones(B, K)
    target = torch.randn(B, K, D)

    def train_step():
        model.train()
        pred = model(ts, states, rtg)
        valid = (mask[:, :-1] * mask[:, 1:]).bool()
        loss = F.l1_loss(pred[:, :-1][valid], target[:, :-1][valid])
        opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 0.25)
        opt.step()
        sched.step()

    dt, _ = time_loop(train_step, a.seconds)
    out["train_step_ms"] = dt * 1e3
    out["train_steps_per_s"] = 1.0 / dt

    # planning: recompute the full window (K steps) per call, eval mode, no grad
    model.eval()
    for n_envs in (1, 8, 64):
        s = torch.randn(n_envs, K, D)
        r = torch.randn(n_envs, K, 1)
        t = torch.arange(K).repeat(n_envs, 1) + 100

        def plan():
            with torch.no_grad():
                return model(t, s, r)[:, -1]

        dt, _ = time_loop(plan, a.seconds / 3)
        out[f"plan_N{n_envs}_us_per_call"] = dt * 1e6
        out[f"plan_N{n_envs}_us_per_env"] = dt * 1e6 / n_envs
    print(json.dumps(out, indent=1))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
