#!/usr/bin/env python3
"""A phri checkpoint in PyTorch: the model's modules as torch.nn, its reservoirs as sparse
matrices, and an evaluation that scores trajectories the way phri does (docs/pytorch.md).

    python3 scripts/torch/phri_torch.py CHECKPOINT DATASET_DIR [--split test] [--metrics FILE]

prints the pooled one-step MSEs of the split in normalized units as one JSON line; with
--metrics (a phri metrics.json) it also prints phri's own test values and exits 1 when any
differs by more than --rtol (default 1e-6, float32 rounding).
"""
import argparse
import csv
import json
import math
import os
import struct
import sys

import torch
from torch import nn

DTYPES = {"F32": torch.float32, "F64": torch.float64, "I64": torch.int64}


def load_safetensors(path):
    """The tensors and metadata of a safetensors file (8-byte header length, JSON, data)."""
    with open(path, "rb") as f:
        raw = f.read()
    (length,) = struct.unpack("<Q", raw[:8])
    header = json.loads(raw[8 : 8 + length])
    metadata = header.pop("__metadata__", {})
    data = raw[8 + length :]
    tensors = {}
    for name, t in header.items():
        begin, end = t["data_offsets"]
        buf = bytearray(data[begin:end])
        tensor = torch.frombuffer(buf, dtype=DTYPES[t["dtype"]]) if end > begin else torch.zeros(0)
        tensors[name] = tensor.reshape(t["shape"]).clone()
    return tensors, metadata


def fcn(n_in, hidden, n_out):
    """Linear → LayerNorm → ReLU → Linear → LayerNorm → ReLU → Linear (indices 0, 1, 3, 4, 6)."""
    return nn.Sequential(nn.Linear(n_in, hidden), nn.LayerNorm(hidden, eps=1e-5), nn.ReLU(),
                         nn.Linear(hidden, hidden), nn.LayerNorm(hidden, eps=1e-5), nn.ReLU(),
                         nn.Linear(hidden, n_out))


class Reservoir:
    """h ← (1 − γ)⊙h + γ⊙act(w_inᵀu + w_rcᵀh + b); act is tanh (real) or tanh(|x|)·e^{i·arg x}."""

    def __init__(self, tensors, prefix, n, n_in):
        def dense(name, rows, cols):
            index = tensors[f"{prefix}.{name}.index"]
            values = torch.complex(tensors[f"{prefix}.{name}.real"], tensors[f"{prefix}.{name}.imag"])
            w = torch.zeros(rows, cols, dtype=torch.complex64)
            if index.numel():
                w[index[:, 0], index[:, 1]] = values
            return w

        self.w_in = dense("w_in", n_in, n)
        self.w_rc = dense("w_rc", n, n)
        self.b = torch.complex(tensors[f"{prefix}.b.real"], tensors[f"{prefix}.b.imag"])
        self.gamma = torch.complex(tensors[f"{prefix}.gamma.real"], tensors[f"{prefix}.gamma.imag"])
        self.complex = bool(torch.any(tensors[f"{prefix}.gamma.imag"] != 0)) or bool(
            torch.any(tensors[f"{prefix}.w_rc.imag"] != 0))
        self.h = torch.zeros(n, dtype=torch.complex64)

    def step(self, u):
        x = u.to(torch.complex64) @ self.w_in + self.h @ self.w_rc + self.b
        if self.complex:
            modulus = x.abs()
            act = torch.where(modulus > 0, torch.tanh(modulus) * x / torch.where(modulus > 0, modulus, 1), 0)
        else:
            act = torch.tanh(x.real).to(torch.complex64)
        self.h = (1 - self.gamma) * self.h + self.gamma * act


class PhriModel(nn.Module):
    MODULES = ["feat_s", "feat_a", "prior_s", "enc_s", "prior_a", "policy", "dyn", "dec"]

    def __init__(self, tensors, config):
        super().__init__()
        o, a, s = config["obs_dim"], config["act_dim"], config["state_dim"]
        n, hid, f = config["n_rc"], config["hidden"], config["history_dim"]
        self.dims = (o, a, s, n)
        self.dynamics = config["flags"].startswith("+D")
        shapes = {"feat_s": (n, f), "feat_a": (n, f), "prior_s": (f, 2 * s), "enc_s": (o + f, 2 * s),
                  "prior_a": (f, 2 * a), "policy": (s + f, 2 * a), "dyn": (s + a, s), "dec": (s, 3 * o)}
        for name in self.MODULES:
            setattr(self, name, fcn(shapes[name][0], hid, shapes[name][1]))
        state = {k: v for k, v in tensors.items() if k.split(".")[0] in self.MODULES}
        self.load_state_dict(state, strict=True)
        self.tensors = tensors

    @torch.no_grad()
    def run(self, obs, act):
        """Walks one normalized trajectory with the means; returns per-step (ô_{t+1}, ã_t, μ_π)."""
        o, a, s, n = self.dims
        rc_s = Reservoir(self.tensors, "rc_s", n, s)
        rc_a = Reservoir(self.tensors, "rc_a", n, a)
        out = []
        for t in range(obs.shape[0] - 1):
            feat_s = self.feat_s(rc_s.h.real)
            feat_a = self.feat_a(rc_a.h.real)
            state = self.enc_s(torch.cat([obs[t], feat_s]))[:s]
            policy = self.policy(torch.cat([state, feat_a]))[:a]
            action = policy if self.dynamics else torch.ones(a)
            pred = self.dec(self.dyn(torch.cat([state, action])))[:o]
            out.append((pred, action, policy))
            rc_s.step(state)
            rc_a.step(act[t])
        return out


def read_trajectories(folder, split, norm):
    with open(os.path.join(folder, "manifest.json")) as f:
        manifest = json.load(f)
    o, a = manifest["obs_dim"], manifest["act_dim"]
    mean = torch.tensor(norm["obs_mean"] + norm["act_mean"], dtype=torch.float64)
    std = torch.tensor(norm["obs_std"] + norm["act_std"], dtype=torch.float64)
    for t in manifest["trajectories"]:
        if t["split"] != split:
            continue
        with open(os.path.join(folder, t["file"])) as f:
            rows = [[float(v) for v in row] for row in list(csv.reader(f))[1:]]
        z = ((torch.tensor(rows, dtype=torch.float64) - mean) / std).to(torch.float32)
        yield z[:, :o], z[:, o : o + a]


def evaluate(checkpoint, dataset, split="test"):
    """Pooled MSEs of the split (docs/metrics.md): obs_mse, action_mse, policy_mse."""
    tensors, metadata = load_safetensors(checkpoint)
    config = json.loads(metadata["config"])
    model = PhriModel(tensors, config).eval()
    sums = {"obs_mse": 0.0, "action_mse": 0.0, "policy_mse": 0.0}
    obs_count = act_count = 0
    for obs, act in read_trajectories(dataset, split, config["normalization"]):
        for t, (pred, action, policy) in enumerate(model.run(obs, act)):
            sums["obs_mse"] += float(((pred.double() - obs[t + 1].double()) ** 2).sum())
            sums["action_mse"] += float(((action.double() - act[t].double()) ** 2).sum())
            sums["policy_mse"] += float(((policy.double() - act[t].double()) ** 2).sum())
            obs_count += obs.shape[1]
            act_count += act.shape[1]
    return {k: v / (obs_count if k == "obs_mse" else act_count) for k, v in sums.items()}


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("checkpoint")
    p.add_argument("dataset")
    p.add_argument("--split", default="test")
    p.add_argument("--metrics", help="phri's metrics.json to compare with")
    p.add_argument("--rtol", type=float, default=1e-6)
    args = p.parse_args()
    torch.set_num_threads(1)
    mine = evaluate(args.checkpoint, args.dataset, args.split)
    if not args.metrics:
        print(json.dumps(mine))
        return 0
    with open(args.metrics) as f:
        theirs = json.load(f)["test"]
    print(json.dumps({"torch": mine, "phri": {k: theirs[k] for k in mine}}))
    bad = [k for k in mine if not math.isclose(mine[k], theirs[k], rel_tol=args.rtol)]
    for k in bad:
        print(f"phri_torch: {k} {mine[k]!r} differs from phri's {theirs[k]!r}", file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
