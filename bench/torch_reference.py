#!/usr/bin/env python3
"""PyTorch reference for `cargo bench -p learner --bench throughput` (benchmark only).

The same paper-size XYZEnv PlatoLTL networks and the same steps, written in PyTorch:
- learner: one PPO minibatch step on 32,768 samples (forward, clipped surrogate, clipped
  value loss, entropy bonus, backward, global gradient-norm clip 1.0, Adam lr 5e-4);
- actor inference: the forward pass for batches of 128 and 1024 environments.

The sequence embedding is a learnable table of 2,000 context embeddings gathered per sample
(ours runs the real GCN + GRU over the contexts inside the step, so this favours PyTorch).
Runs in float32 and, where the CPU has it, bfloat16 autocast (oneDNN uses AMX on Sapphire
Rapids). Prints one JSON object on the last line; the Rust bench reads it when
PLATO_TORCH_PYTHON names this interpreter. PyTorch is never a dependency of the product.

    python bench/torch_reference.py --threads 2
"""

import argparse
import json
import math
import statistics
import time

import torch
from torch import nn

OBS, ACT, GRU, CONTEXTS = 3, 3, 64, 2000
OBS_MLP, AC = [256, 256, 256], [512, 512]
LN_2PI = math.log(2 * math.pi)


def mlp(sizes, relu_out):
    layers = []
    for i, (a, b) in enumerate(zip(sizes, sizes[1:])):
        layers.append(nn.Linear(a, b))
        if relu_out or i < len(sizes) - 2:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


class ActorCritic(nn.Module):
    def __init__(self):
        super().__init__()
        self.obs = mlp([OBS] + OBS_MLP, True)
        self.seq_table = nn.Parameter(torch.randn(CONTEXTS, GRU) * 0.1)
        joint = OBS_MLP[-1] + GRU
        self.actor = mlp([joint] + AC, True)
        self.head = nn.Linear(AC[-1], ACT)
        self.std_head = nn.Linear(AC[-1], ACT)
        self.eps_head = nn.Linear(AC[-1], 1)
        self.critic = mlp([joint] + AC + [1], False)

    def forward(self, obs, ctx):
        x = torch.cat([self.obs(obs), self.seq_table[ctx]], 1)
        h = self.actor(x)
        mean = torch.tanh(self.head(h))
        std = nn.functional.softplus(torch.tanh(self.std_head(h)))
        return mean, std, self.eps_head(h), self.critic(x).squeeze(1)


def log_prob_entropy(mean, std, eps_logit, actions, took_eps, allowed):
    p = torch.sigmoid(eps_logit).clamp(1e-3, 1 - 1e-3)
    z = (actions - mean) / std
    gauss = (-0.5 * z * z - std.log() - 0.5 * LN_2PI).sum(1, keepdim=True)
    lp = took_eps * p.log() + (1 - took_eps) * (gauss + allowed * (1 - p).log())
    ent = (std.log() + 0.5 + 0.5 * LN_2PI).sum(1, keepdim=True)
    ent = ent * (allowed * (1 - p) + (1 - allowed))
    return lp.squeeze(1), ent.squeeze(1)


def learner_step(model, opt, b, bf16):
    with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
        mean, std, eps_logit, value = model(b["obs"], b["ctx"])
    mean, std, eps_logit, value = mean.float(), std.float(), eps_logit.float(), value.float()
    lp, ent = log_prob_entropy(mean, std, eps_logit, b["actions"], b["took"], b["allowed"])
    ratio = (lp - b["old_lp"]).exp()
    adv = b["adv"]
    pg = torch.max(-adv * ratio, -adv * ratio.clamp(0.8, 1.2)).mean()
    v_clipped = b["old_v"] + (value - b["old_v"]).clamp(-0.2, 0.2)
    vl = 0.5 * torch.max((value - b["ret"]) ** 2, (v_clipped - b["ret"]) ** 2).mean()
    loss = pg + 0.5 * vl - 0.003 * ent.mean()
    opt.zero_grad(set_to_none=True)
    loss.backward()
    nn.utils.clip_grad_norm_(model.parameters(), 1.0)
    opt.step()


def batch(n):
    i = torch.arange(n)
    return {
        "obs": ((i.repeat_interleave(OBS) % 200).float() / 100 - 1).reshape(n, OBS),
        "ctx": i % CONTEXTS,
        "actions": ((i.repeat_interleave(ACT) % 97).float() / 48.5 - 1).reshape(n, ACT),
        "took": torch.zeros(n, 1),
        "allowed": torch.zeros(n, 1),
        "old_lp": torch.full((n,), -2.0),
        "old_v": torch.full((n,), 0.1),
        "adv": torch.randn(n) * 0.1,
        "ret": torch.randn(n) * 0.1,
    }


def timed(f, reps):
    f()  # warm-up (oneDNN primitive creation)
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--samples", type=int, default=32768)
    ap.add_argument("--reps", type=int, default=5)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(1)
    out = {"torch": torch.__version__, "threads": args.threads}
    b = batch(args.samples)
    bf16_ok = torch.backends.mkldnn.is_available() and torch.ops.mkldnn._is_mkldnn_bf16_supported()
    for name, bf16 in [("f32", False), ("bf16", True)]:
        if bf16 and not bf16_ok:
            continue
        model = ActorCritic()
        opt = torch.optim.Adam(model.parameters(), lr=5e-4, eps=1e-8)
        s = timed(lambda: learner_step(model, opt, b, bf16), args.reps)
        out[f"learner_{name}"] = args.samples / s
        for n in [128, 1024]:
            obs, ctx = b["obs"][:n], b["ctx"][:n]

            def infer():
                with torch.no_grad(), torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
                    model(obs, ctx)

            out[f"inference{n}_{name}"] = n / timed(infer, 20)
        print(f"{name}: learner {out[f'learner_{name}']:.0f} samples/s, inference batch 1024 "
              f"{out[f'inference1024_{name}']:.0f} samples/s")
    a = torch.randn(4096, 512)
    w = torch.randn(512, 512)
    out["matmul_f32_gflops"] = 2 * 4096 * 512 * 512 / timed(lambda: a @ w, 7) / 1e9
    print(json.dumps(out))


if __name__ == "__main__":
    main()
