#!/usr/bin/python3
"""PyTorch peer of BM_Sac_Update: the same SAC gradient step (SB3 v1.3.0 SAC.train() body, and
AF-Guide's guided variant), obs 17, act 6, batch 256, 256-256 ReLU networks, float32, one fixed
batch, Adam 3e-4. Times updates after a warm-up at a given thread count.

Run with Debian's python3-torch (+ libopenblas0-openmp) and the malloc settings nn_bench uses:
  MALLOC_MMAP_THRESHOLD_=33554432 MALLOC_TRIM_THRESHOLD_=17179869184 MALLOC_TOP_PAD_=268435456 \
  OMP_NUM_THREADS=1 /usr/bin/python3 suite/bench/sac_update_torch.py --threads 1 [--guided]
Prints one JSON line: {"name", "threads", "ms_per_update" (wall), "cpu_ms_per_update" (process
CPU time), "updates", "torch", "blas" (the BLAS libraries the process mapped)}.
"""
import argparse
import json
import time

import torch
import torch.nn as nn
import torch.nn.functional as F


def mlp(sizes, relu_last=False):
    layers = []
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
        layers.append(nn.Linear(a, b))
        if i + 2 < len(sizes) or relu_last:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


class Actor(nn.Module):  # SB3 Actor: latent_pi (ReLU after each hidden layer), mu, log_std
    def __init__(self, obs_dim, act_dim, h):
        super().__init__()
        self.latent_pi = mlp([obs_dim, h, h], relu_last=True)
        self.mu = nn.Linear(h, act_dim)
        self.log_std = nn.Linear(h, act_dim)

    def action_log_prob(self, obs):
        latent = self.latent_pi(obs)
        mean = self.mu(latent)
        log_std = torch.clamp(self.log_std(latent), -20, 2)
        dist = torch.distributions.Normal(mean, torch.ones_like(mean) * log_std.exp())
        u = dist.rsample()
        a = torch.tanh(u)
        logp = dist.log_prob(u).sum(dim=1) - torch.sum(torch.log(1 - a ** 2 + 1e-6), dim=1)
        return a, logp


class Critic(nn.Module):  # SB3 ContinuousCritic: n_critics q networks on cat(obs, act)
    def __init__(self, obs_dim, act_dim, h, n):
        super().__init__()
        self.q_networks = nn.ModuleList([mlp([obs_dim + act_dim, h, h, 1]) for _ in range(n)])

    def forward(self, obs, act):
        x = torch.cat([obs, act], dim=1)
        return tuple(q(x) for q in self.q_networks)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--guided", action="store_true")
    p.add_argument("--updates", type=int, default=300)
    p.add_argument("--warmup", type=int, default=30)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    O, A, H, B = 17, 6, 256, 256
    gamma, tau, lr, beta = 0.99, 0.005, 3e-4, 3.0
    actor = Actor(O, A, H)
    critic = Critic(O, A, H, 2)
    critic_target = Critic(O, A, H, 2)
    critic_target.load_state_dict(critic.state_dict())
    guide = Critic(O, A, H, 1)
    log_ent_coef = torch.zeros(1, requires_grad=True)
    target_entropy = -float(A)
    actor_opt = torch.optim.Adam(actor.parameters(), lr=lr)
    critic_opt = torch.optim.Adam(critic.parameters(), lr=lr)
    guide_opt = torch.optim.Adam(guide.parameters(), lr=lr)
    ent_opt = torch.optim.Adam([log_ent_coef], lr=lr)
    obs, next_obs = torch.randn(B, O), torch.randn(B, O)
    act = torch.rand(B, A) * 2 - 1
    rew, r_g = torch.randn(B, 1), -torch.rand(B, 1)
    dones = (torch.rand(B, 1) < 0.01).float()
    critic_params, target_params = list(critic.parameters()), list(critic_target.parameters())

    def update():
        actions_pi, log_prob = actor.action_log_prob(obs)
        log_prob = log_prob.reshape(-1, 1)
        ent_coef = torch.exp(log_ent_coef.detach())
        ent_coef_loss = -(log_ent_coef * (log_prob + target_entropy).detach()).mean()
        ent_opt.zero_grad()
        ent_coef_loss.backward()
        ent_opt.step()
        with torch.no_grad():
            next_actions, next_log_prob = actor.action_log_prob(next_obs)
            next_q = torch.cat(critic_target(next_obs, next_actions), dim=1)
            next_q, _ = torch.min(next_q, dim=1, keepdim=True)
            next_q = next_q - ent_coef * next_log_prob.reshape(-1, 1)
            target_q = rew + (1 - dones) * gamma * next_q
        current_q = critic(obs, act)
        critic_loss = 0.5 * sum(F.mse_loss(q, target_q) for q in current_q)
        critic_opt.zero_grad()
        critic_loss.backward()
        critic_opt.step()
        if args.guided:
            guide_loss = F.mse_loss(guide(obs, act)[0], r_g)
            guide_opt.zero_grad()
            guide_loss.backward()
            guide_opt.step()
        q_pi = torch.cat(critic(obs, actions_pi), dim=1)
        min_q, _ = torch.min(q_pi, dim=1, keepdim=True)
        if args.guided:
            min_q = min_q + beta * guide(obs, actions_pi)[0]
        actor_loss = (ent_coef * log_prob - min_q).mean()
        actor_opt.zero_grad()
        actor_loss.backward()
        actor_opt.step()
        with torch.no_grad():  # SB3 polyak_update
            for tp, sp in zip(target_params, critic_params):
                tp.data.mul_(1 - tau)
                torch.add(tp.data, sp.data, alpha=tau, out=tp.data)

    for _ in range(args.warmup):
        update()
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(args.updates):
        update()
    dt, dc = time.perf_counter() - t0, time.process_time() - c0
    # which BLAS the process really loaded (Debian's alternatives decide it)
    with open("/proc/self/maps") as f:
        libs = sorted({line.split()[-1] for line in f if "blas" in line.lower() and "/" in line})
    print(json.dumps({"name": "torch_sac_update" + ("_guided" if args.guided else ""),
                      "threads": args.threads, "ms_per_update": 1e3 * dt / args.updates,
                      "cpu_ms_per_update": 1e3 * dc / args.updates, "updates": args.updates,
                      "torch": torch.__version__, "blas": libs}))


if __name__ == "__main__":
    main()
