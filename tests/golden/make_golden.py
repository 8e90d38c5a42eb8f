#!/usr/bin/python3
"""Writes the PyTorch golden files the C++ nn and sac tests read (they never need torch).

Run with Debian's python3-torch:  env -u OPENBLAS_CORETYPE /usr/bin/python3 tests/golden/make_golden.py
(this VM sets OPENBLAS_CORETYPE=Haswell machine-wide; the committed files were made with
OpenBLAS's own AVX-512 kernels, and are reproduced byte for byte that way.)
Files (float32, our layout: matrices column-major with columns = samples, Linear weights
(out x in), flat parameter vectors in ParamStore order: layer 0 weight, layer 0 bias, ...):
  mlp.bin    forward and backward of a small ReLU MLP
  gpt.bin    forward and backward of one post-LN GPT block (causal attention, GELU MLP)
  sac.bin    one SB3-v1.3.0-style SAC update (twin critics, auto entropy, Polyak)
  gsac.bin   one Guided SAC update (AF-Guide: extra critic Q_g, beta = 3)
  sac25.bin, gsac25.bin  25 successive updates of each, a fresh batch and noise per step
Format: b"AFBGOLD1", u32 count, then per tensor: u32 name length, name, u32 rows, u32 cols,
rows*cols float32 (column-major).
"""
import math
import os
import struct

import torch
import torch.nn as nn
import torch.nn.functional as F

torch.set_num_threads(1)
HERE = os.path.dirname(os.path.abspath(__file__))


def write(path, tensors):
    with open(path, "wb") as f:
        f.write(b"AFBGOLD1")
        f.write(struct.pack("<I", len(tensors)))
        for name, t in tensors:
            t = t.detach().to(torch.float32)
            if t.dim() == 0:
                t = t.reshape(1, 1)
            if t.dim() == 1:
                t = t.reshape(-1, 1)
            rows, cols = t.shape
            f.write(struct.pack("<I", len(name)))
            f.write(name.encode())
            f.write(struct.pack("<II", rows, cols))
            # column-major = row-major bytes of the transpose
            f.write(t.t().contiguous().numpy().tobytes())
    print(f"wrote {path} ({os.path.getsize(path)} bytes)")


def flat(modules):
    """Flat parameter vector in ParamStore order: for each Linear, W column-major, then b."""
    parts = []
    for m in modules:
        parts.append(m.weight.detach().t().reshape(-1))
        if m.bias is not None:
            parts.append(m.bias.detach().reshape(-1))
    return torch.cat(parts)


def flat_grad(modules):
    parts = []
    for m in modules:
        parts.append(m.weight.grad.t().reshape(-1))
        if m.bias is not None:
            parts.append(m.bias.grad.reshape(-1))
    return torch.cat(parts)


# ---------------------------------------------------------------------------------------------
def make_mlp():
    torch.manual_seed(1)
    sizes = [6, 16, 16, 4]
    layers = [nn.Linear(a, b) for a, b in zip(sizes[:-1], sizes[1:])]
    N = 5
    x = torch.randn(N, sizes[0], requires_grad=True)
    dy = torch.randn(N, sizes[-1])
    h = x
    for i, l in enumerate(layers):
        h = l(h)
        if i + 1 < len(layers):
            h = torch.relu(h)
    h.backward(dy)
    write(os.path.join(HERE, "mlp.bin"), [
        ("params", flat(layers)), ("x", x.t()), ("dy", dy.t()), ("y", h.t()),
        ("grads", flat_grad(layers)), ("dx", x.grad.t())])


# ---------------------------------------------------------------------------------------------
class CausalAttention(nn.Module):
    def __init__(self, C, NH):
        super().__init__()
        self.NH = NH
        self.q_net, self.k_net, self.v_net = nn.Linear(C, C), nn.Linear(C, C), nn.Linear(C, C)
        self.proj_net = nn.Linear(C, C)

    def forward(self, x):
        B, T, C = x.shape
        N, D = self.NH, C // self.NH
        q = self.q_net(x).view(B, T, N, D).transpose(1, 2)
        k = self.k_net(x).view(B, T, N, D).transpose(1, 2)
        v = self.v_net(x).view(B, T, N, D).transpose(1, 2)
        w = q @ k.transpose(2, 3) / math.sqrt(D)
        mask = torch.tril(torch.ones(T, T)).view(1, 1, T, T)
        w = w.masked_fill(mask == 0, float("-inf"))
        p = F.softmax(w, dim=-1)
        a = (p @ v).transpose(1, 2).contiguous().view(B, T, N * D)
        return self.proj_net(a)


class Block(nn.Module):  # post-LN, as AFDT (dropout off: eval mode)
    def __init__(self, C, NH):
        super().__init__()
        self.attention = CausalAttention(C, NH)
        self.mlp = nn.Sequential(nn.Linear(C, 4 * C), nn.GELU(), nn.Linear(4 * C, C))
        self.ln1, self.ln2 = nn.LayerNorm(C), nn.LayerNorm(C)

    def forward(self, x):
        x = self.ln1(x + self.attention(x))
        return self.ln2(x + self.mlp(x))


def make_gpt():
    torch.manual_seed(2)
    C, NH, B, T = 16, 2, 2, 5
    blk = Block(C, NH)
    with torch.no_grad():  # move LayerNorm away from 1/0 so its gradients are exercised
        for ln in (blk.ln1, blk.ln2):
            ln.weight.add_(0.1 * torch.randn(C))
            ln.bias.add_(0.1 * torch.randn(C))
    x = torch.randn(B, T, C, requires_grad=True)
    dy = torch.randn(B, T, C)
    y = blk(x)
    y.backward(dy)
    a = blk.attention
    order = [("attention.q_net", a.q_net), ("attention.k_net", a.k_net),
             ("attention.v_net", a.v_net), ("attention.proj_net", a.proj_net),
             ("mlp.0", blk.mlp[0]), ("mlp.2", blk.mlp[2]), ("ln1", blk.ln1), ("ln2", blk.ln2)]
    tensors = []
    for name, m in order:
        w = m.weight if isinstance(m, nn.LayerNorm) else m.weight
        tensors += [(f"blocks.0.{name}.weight", w), (f"blocks.0.{name}.bias", m.bias),
                    (f"grad.blocks.0.{name}.weight", w.grad),
                    (f"grad.blocks.0.{name}.bias", m.bias.grad)]
    cols = lambda t: t.reshape(B * T, C).t()  # (C x BT), column b*T + t
    tensors += [("x", cols(x)), ("dy", cols(dy)), ("y", cols(y)), ("dx", cols(x.grad))]
    write(os.path.join(HERE, "gpt.bin"), tensors)


# ---------------------------------------------------------------------------------------------
def mlp(sizes):
    return [nn.Linear(a, b) for a, b in zip(sizes[:-1], sizes[1:])]


def run(layers, x):
    for i, l in enumerate(layers):
        x = l(x)
        if i + 1 < len(layers):
            x = torch.relu(x)
    return x


def params(layers):
    return [p for l in layers for p in l.parameters()]


def make_sac(path, guided, steps=1, seed=None):
    """SAC gradient steps as SB3 v1.3.0 SAC.train() does them (AF-Guide order if guided).

    steps == 1 writes one batch and the weights after it; steps > 1 draws a fresh batch and
    noise for every step (keys suffixed _k) and writes the stats of every step (5 x steps) and
    the weights after the last, so Adam's bias correction, the entropy coefficient's optimizer
    and the Polyak averages are checked over many steps, not just the first.
    """
    torch.manual_seed(seed if seed is not None else (3 if not guided else 4))
    obs_dim, act_dim, H, B = 17, 6, 64, 64
    gamma, tau, lr, beta = 0.99, 0.005, 3e-4, 3.0
    trunk = mlp([obs_dim, H, H])
    mu, log_std_head = nn.Linear(H, act_dim), nn.Linear(H, act_dim)
    q1, q2 = mlp([obs_dim + act_dim, H, H, 1]), mlp([obs_dim + act_dim, H, H, 1])
    qg = mlp([obs_dim + act_dim, H, H, 1])
    qt1, qt2 = mlp([obs_dim + act_dim, H, H, 1]), mlp([obs_dim + act_dim, H, H, 1])
    for t, s in ((qt1, q1), (qt2, q2)):
        for a, b in zip(params(t), params(s)):
            a.data.copy_(b.data)
    log_ent_coef = torch.zeros(1, requires_grad=True)
    target_entropy = -float(act_dim)
    actor_p = params(trunk) + list(mu.parameters()) + list(log_std_head.parameters())
    actor_opt = torch.optim.Adam(actor_p, lr=lr)
    critic_opt = torch.optim.Adam(params(q1) + params(q2), lr=lr)
    qg_opt = torch.optim.Adam(params(qg), lr=lr)
    ent_opt = torch.optim.Adam([log_ent_coef], lr=lr)

    def actor_flat():
        # our fused head: rows [0, A) = mean head, [A, 2A) = log_std head
        head_w = torch.cat([mu.weight, log_std_head.weight], 0).detach()
        head_b = torch.cat([mu.bias, log_std_head.bias], 0).detach()
        return torch.cat([flat(trunk), head_w.t().reshape(-1), head_b])

    init = [("actor_init", actor_flat()), ("q1_init", flat(q1)), ("q2_init", flat(q2)),
            ("qg_init", flat(qg))]

    def sample(o, eps):
        latent = torch.relu(run(trunk, o))
        mean = mu(latent)
        log_std = torch.clamp(log_std_head(latent), -20, 2)
        std = torch.ones_like(mean) * log_std.exp()
        u = mean + std * eps  # rsample with the given noise
        a = torch.tanh(u)
        logp = torch.distributions.Normal(mean, std).log_prob(u).sum(dim=1)
        logp = logp - torch.sum(torch.log(1 - a ** 2 + 1e-6), dim=1)
        return a, logp

    def update(obs, act, rew, next_obs, term, r_g, eps_pi, eps_next):
        # 1. entropy coefficient, with the pre-update alpha used below
        actions_pi, log_prob = sample(obs, eps_pi)
        log_prob = log_prob.reshape(-1, 1)
        ent_coef = torch.exp(log_ent_coef.detach())
        ent_coef_loss = -(log_ent_coef * (log_prob + target_entropy).detach()).mean()
        ent_opt.zero_grad()
        ent_coef_loss.backward()
        ent_opt.step()
        # 2. critics
        with torch.no_grad():
            next_a, next_logp = sample(next_obs, eps_next)
            xn = torch.cat([next_obs, next_a], 1)
            next_q = torch.min(torch.cat([run(qt1, xn), run(qt2, xn)], 1), dim=1, keepdim=True)[0]
            next_q = next_q - ent_coef * next_logp.reshape(-1, 1)
            target_q = rew + (1 - term) * gamma * next_q
        xsa = torch.cat([obs, act], 1)
        critic_loss = 0.5 * sum(F.mse_loss(run(q, xsa), target_q) for q in (q1, q2))
        critic_opt.zero_grad()
        critic_loss.backward()
        critic_opt.step()
        # 3. guiding critic (gamma = 0, no target network)
        qg_loss = torch.zeros(())
        if guided:
            qg_loss = F.mse_loss(run(qg, xsa), r_g)
            qg_opt.zero_grad()
            qg_loss.backward()
            qg_opt.step()
        # 4. actor against the updated critics
        xpi = torch.cat([obs, actions_pi], 1)
        min_q = torch.min(torch.cat([run(q1, xpi), run(q2, xpi)], 1), dim=1, keepdim=True)[0]
        if guided:
            min_q = min_q + beta * run(qg, xpi)
        actor_loss = (ent_coef * log_prob - min_q).mean()
        actor_opt.zero_grad()
        actor_loss.backward()
        actor_opt.step()
        # 5. Polyak
        with torch.no_grad():
            for t, s in ((qt1, q1), (qt2, q2)):
                for a, b in zip(params(t), params(s)):
                    a.data.mul_(1 - tau)
                    torch.add(a.data, b.data, alpha=tau, out=a.data)
        return torch.tensor([actor_loss.item(), critic_loss.item(), ent_coef_loss.item(),
                             ent_coef.item(), qg_loss.item()])

    batches, all_stats = [], []
    for k in range(steps):
        obs = torch.randn(B, obs_dim)
        act = torch.rand(B, act_dim) * 2 - 1
        rew = torch.randn(B, 1)
        next_obs = torch.randn(B, obs_dim)
        term = (torch.rand(B, 1) < 0.2).float()
        r_g = -torch.rand(B, 1) * 3
        eps_pi = torch.randn(B, act_dim)
        eps_next = torch.randn(B, act_dim)
        all_stats.append(update(obs, act, rew, next_obs, term, r_g, eps_pi, eps_next))
        suffix = "" if steps == 1 else f"_{k}"
        batches += [
            ("obs" + suffix, obs.t()), ("act" + suffix, act.t()), ("reward" + suffix, rew.t()),
            ("next_obs" + suffix, next_obs.t()), ("terminated" + suffix, term.t()),
            ("r_g" + suffix, r_g.t()), ("eps_pi" + suffix, eps_pi.t()),
            ("eps_next" + suffix, eps_next.t())]
    stats = all_stats[0] if steps == 1 else torch.stack(all_stats, 1)
    write(path, init + batches + [("stats", stats),
        ("actor_after", actor_flat()), ("q1_after", flat(q1)), ("q2_after", flat(q2)),
        ("qg_after", flat(qg)), ("qt1_after", flat(qt1)), ("qt2_after", flat(qt2)),
        ("log_alpha_after", log_ent_coef.detach())])


if __name__ == "__main__":
    make_mlp()
    make_gpt()
    make_sac(os.path.join(HERE, "sac.bin"), guided=False)
    make_sac(os.path.join(HERE, "gsac.bin"), guided=True)
    make_sac(os.path.join(HERE, "sac25.bin"), guided=False, steps=25, seed=5)
    make_sac(os.path.join(HERE, "gsac25.bin"), guided=True, steps=25, seed=6)
