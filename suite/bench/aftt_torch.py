#!/usr/bin/python3
"""PyTorch peer of tt_bench's training step: the same AFTT network (GPT, 4 pre-LN layers x 4 heads
x 128, state dim 17 so 19 tokens per transition, 100 bins, dropout 0.1, one head per token type)
trained the same way: batch 64 windows of 10 transitions (189 fed tokens), cross-entropy of every
next token, AdamW(6e-4, betas 0.9/0.95, weight decay 0.1 on the Linear weights), clip 1.0.

The attention hides value tokens from every query, as afbench's does (algos/planners/aftt_model.h);
the multiply-adds per step are afbench's TtNet::ForwardMacs x 3 (forward, and backward at twice).

Run with the thread count and malloc settings of the C++ side, e.g.
  OMP_NUM_THREADS=2 MALLOC_MMAP_THRESHOLD_=33554432 MALLOC_TRIM_THRESHOLD_=17179869184 \
  MALLOC_TOP_PAD_=268435456 /usr/bin/python3 suite/bench/aftt_torch.py --threads 2 --json out.json
"""
import argparse
import json
import math

import torch
import torch.nn as nn
import torch.nn.functional as F

from afdt_torch import time_loop  # the same timing loop as the AFDT peer (this folder)


class Attention(nn.Module):
    def __init__(self, c, heads, seq, m, drop):
        super().__init__()
        self.heads = heads
        self.query, self.key, self.value, self.proj = (nn.Linear(c, c) for _ in range(4))
        self.att_drop, self.resid_drop = nn.Dropout(drop), nn.Dropout(drop)
        i = torch.arange(seq)
        # key j visible to query i: causal, and not a value token (j % M == M - 1)
        visible = (i[None, :] <= i[:, None]) & (i[None, :] % m != m - 1)
        self.register_buffer("visible", visible.view(1, 1, seq, seq))

    def forward(self, x):
        b, t, c = x.shape
        h, d = self.heads, c // self.heads
        q = self.query(x).view(b, t, h, d).transpose(1, 2)
        k = self.key(x).view(b, t, h, d).transpose(1, 2)
        v = self.value(x).view(b, t, h, d).transpose(1, 2)
        w = (q @ k.transpose(-2, -1)) / math.sqrt(d)
        w = w.masked_fill(~self.visible[..., :t, :t], float("-inf"))
        w = self.att_drop(F.softmax(w, dim=-1))
        y = (w @ v).transpose(1, 2).contiguous().view(b, t, c)
        return self.resid_drop(self.proj(y))


class Block(nn.Module):
    def __init__(self, c, heads, seq, m, drop):
        super().__init__()
        self.ln1, self.ln2 = nn.LayerNorm(c), nn.LayerNorm(c)
        self.attn = Attention(c, heads, seq, m, drop)
        self.mlp = nn.Sequential(nn.Linear(c, 4 * c), nn.GELU(), nn.Linear(4 * c, c),
                                 nn.Dropout(drop))

    def forward(self, x):
        x = x + self.attn(self.ln1(x))
        return x + self.mlp(self.ln2(x))


class Aftt(nn.Module):
    def __init__(self, state_dim=17, bins=100, c=128, layers=4, heads=4, context=10, drop=0.1):
        super().__init__()
        self.m, self.v = state_dim + 2, bins
        seq = context * self.m
        self.tok_emb = nn.Embedding(bins * self.m, c)
        self.pos_emb = nn.Parameter(torch.zeros(1, seq, c))
        self.drop = nn.Dropout(drop)
        self.blocks = nn.Sequential(*[Block(c, heads, seq, self.m, drop) for _ in range(layers)])
        self.ln_f = nn.LayerNorm(c)
        self.heads = nn.ModuleList(nn.Linear(c, bins, bias=False) for _ in range(self.m))

    def forward(self, tokens):
        b, t = tokens.shape
        types = torch.arange(t) % self.m
        x = self.drop(self.tok_emb(tokens + types * self.v) + self.pos_emb[:, :t])
        z = self.ln_f(self.blocks(x))
        logits = z.new_empty(b, t, self.v)
        for k in range(self.m):  # column t scores token t + 1, by the head of t's type
            logits[:, k::self.m] = self.heads[k](z[:, k::self.m])
        return logits


def forward_macs(b, t, c=128, layers=4, bins=100):
    bt = b * t
    return layers * (bt * 12 * c * c + b * t * t * c) + bt * c * bins


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--json", default="")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(0)
    B, T = 64, 10 * 19 - 1
    model = Aftt()
    # weight decay on the Linear weights only, as afbench's TtNet::Decayed
    groups = {True: [], False: []}
    for n, p in model.named_parameters():
        groups[n.endswith(".weight") and "ln" not in n and "tok_emb" not in n].append(p)
    opt = torch.optim.AdamW([{"params": groups[True], "weight_decay": 0.1},
                             {"params": groups[False], "weight_decay": 0.0}],
                            lr=6e-4, betas=(0.9, 0.95))
    tokens = torch.randint(0, 100, (B, T))
    targets = torch.randint(0, 100, (B, T))

    def train_step():
        model.train()
        logits = model(tokens)
        loss = F.cross_entropy(logits.reshape(-1, 100), targets.reshape(-1))
        opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
        opt.step()

    dt, n = time_loop(train_step, a.seconds, warmup=2)
    macs = 3 * forward_macs(B, T)
    out = {"torch": torch.__version__, "threads": a.threads, "batch": B, "tokens": T,
           "steps_timed": n, "train_step_ms": dt * 1e3, "train_steps_per_s": 1.0 / dt,
           "gflop_per_step": 2 * macs * 1e-9, "gflop_per_s": 2 * macs * 1e-9 / dt}
    text = json.dumps(out, indent=1)
    if a.json:
        with open(a.json, "w") as f:
            f.write(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
