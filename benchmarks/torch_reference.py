#!/usr/bin/python3
"""PyTorch reference of the phri model (docs/model.md), timed for comparison with `phri bench`.

Same modules and sizes (FCN with LayerNorm and ReLU, H hidden units; sparse complex reservoirs
of N neurons; Normal heads and a Student-t decoder), the loss of eq. (loss_total) and one
td-AmsGrad step per time step on random data of the preset's shapes. Reservoirs are stored
sparse (real and imaginary parts as separate CSR matrices), as phri stores them.

Prints one JSON line: sample_steps_per_s, ms_per_step, threads, torch version and the BLAS
library that torch's matrix products resolved to.
"""
import argparse
import json
import math
import os
import time
import warnings

import torch
from torch import nn
import torch.nn.functional as F

warnings.filterwarnings("ignore", message="Sparse CSR tensor support")

PRESETS = {
    "paper": dict(n_rc=1000, hidden=100, batch=44),
    "quick": dict(n_rc=200, hidden=64, batch=44),
}
OBS, ACT, STATE, HISTORY = 60, 3, 3, 16


def fcn(n_in, hidden, n_out):
    return nn.Sequential(nn.Linear(n_in, hidden), nn.LayerNorm(hidden), nn.ReLU(),
                         nn.Linear(hidden, hidden), nn.LayerNorm(hidden), nn.ReLU(),
                         nn.Linear(hidden, n_out))


class ComplexReservoir:
    """docs/model.md#reservoirs: sparse w_in, w_rc, b with p = N^-0.9, spectral radius 0.9,
    leak with phase bound."""

    def __init__(self, n, n_in, gen):
        p = n ** -0.9

        def sparse(rows, cols):
            mask = torch.rand(rows, cols, generator=gen) < p
            re = (torch.rand(rows, cols, generator=gen) * 2 - 1) * mask
            im = (torch.rand(rows, cols, generator=gen) * 2 - 1) * mask
            return torch.complex(re, im)

        w_in = sparse(n_in, n) / (1 + n_in)
        w_rc = sparse(n, n)
        radius = torch.linalg.eigvals(w_rc.to(torch.complex128)).abs().max().item()
        if radius > 0:
            w_rc = w_rc * (0.9 / radius)
        b = sparse(1, n)[0] / (1 + n_in)
        mag = 1 - torch.rand(n, generator=gen)
        phase = torch.rand(n, generator=gen) * torch.arccos(mag / 2)
        self.gamma = torch.polar(mag, phase)
        # x = u·w_in + h·w_rc, as transposed CSR products on the real and imaginary parts.
        self.w_in = [w_in.real.t().to_sparse_csr(), w_in.imag.t().to_sparse_csr()]
        self.w_rc = [w_rc.real.t().to_sparse_csr(), w_rc.imag.t().to_sparse_csr()]
        self.b = b

    def step(self, u, h):
        hr, hi = h.real.t().contiguous(), h.imag.t().contiguous()
        ut = u.t().contiguous()
        xr = self.w_in[0] @ ut + self.w_rc[0] @ hr - self.w_rc[1] @ hi
        xi = self.w_in[1] @ ut + self.w_rc[0] @ hi + self.w_rc[1] @ hr
        x = torch.complex(xr.t(), xi.t()) + self.b
        act = torch.polar(torch.tanh(x.abs()), x.angle())
        return (1 - self.gamma) * h + self.gamma * act


class TdAmsGrad(torch.optim.Optimizer):
    """docs/model.md#optimizer-td-amsgrad: t-momentum with decaying AmsGrad."""

    def __init__(self, params, lr=1e-4, betas=(0.9, 0.999), eps=1e-8, k_dof=1.0, decay=0.999):
        super().__init__(params, dict(lr=lr, betas=betas, eps=eps, k_dof=k_dof, decay=decay))

    @torch.no_grad()
    def step(self):
        for group in self.param_groups:
            b1, b2 = group["betas"]
            for p in group["params"]:
                g = p.grad
                st = self.state[p]
                if not st:
                    st["k"] = 0
                    st["m"] = torch.zeros_like(p)
                    st["v"] = torch.zeros_like(p)
                    st["vmax"] = torch.zeros_like(p)
                    st["W"] = b1 / (1 - b1)
                st["k"] += 1
                d = p.numel()
                nu = group["k_dof"] * d
                dist = ((g - st["m"]) ** 2 / (st["v"] + group["eps"])).sum().item()
                w = (d + nu) / (nu + dist)
                one_minus = w / (st["W"] + w)
                st["W"] = b1 * (st["W"] + w)
                st["m"].mul_(1 - one_minus).add_(g, alpha=one_minus)
                st["v"].mul_(b2).addcmul_(g, g, value=1 - b2)
                torch.maximum(st["vmax"] * group["decay"], st["v"], out=st["vmax"])
                k = st["k"]
                denom = st["vmax"].sqrt() / math.sqrt(1 - b2 ** k) + group["eps"]
                p.addcdiv_(st["m"], denom, value=-group["lr"] / (1 - b1 ** k))


def normal_params(out):
    mean, raw = out.chunk(2, dim=-1)
    return mean, F.softplus(raw) + 1e-3


def kl_normal(mq, sq, mp, sp):
    return (torch.log(sp / sq) + (sq ** 2 + (mq - mp) ** 2) / (2 * sp ** 2) - 0.5).sum(-1)


def log_normal(x, m, s):
    return (-0.5 * ((x - m) / s) ** 2 - torch.log(s) - 0.5 * math.log(2 * math.pi)).sum(-1)


def log_student_t(x, loc, scale, df):
    z = (x - loc) / scale
    return (torch.lgamma((df + 1) / 2) - torch.lgamma(df / 2) - 0.5 * torch.log(df * math.pi)
            - torch.log(scale) - (df + 1) / 2 * torch.log1p(z * z / df)).sum(-1)


class PhriModel(nn.Module):
    def __init__(self, n_rc, hidden, gen):
        super().__init__()
        self.rc_s = ComplexReservoir(n_rc, STATE, gen)
        self.rc_a = ComplexReservoir(n_rc, ACT, gen)
        self.feat_s = fcn(n_rc, hidden, HISTORY)
        self.feat_a = fcn(n_rc, hidden, HISTORY)
        self.prior_s = fcn(HISTORY, hidden, 2 * STATE)
        self.enc_s = fcn(OBS + HISTORY, hidden, 2 * STATE)
        self.prior_a = fcn(HISTORY, hidden, 2 * ACT)
        self.policy = fcn(STATE + HISTORY, hidden, 2 * ACT)
        self.dyn = fcn(STATE + ACT, hidden, STATE)
        self.dec = fcn(STATE, hidden, 3 * OBS)

    def loss(self, o_t, o_next, a_t, hs, ha, betas):
        fs = self.feat_s(hs.real)
        fa = self.feat_a(ha.real)
        mps, sps = normal_params(self.prior_s(fs))
        mq, sq = normal_params(self.enc_s(torch.cat([o_t, fs], -1)))
        s = mq + sq * torch.randn_like(mq)
        mpa, spa = normal_params(self.prior_a(fa))
        mpi, spi = normal_params(self.policy(torch.cat([s, fa], -1)))
        a_tilde = mpi + spi * torch.randn_like(mpi)
        loc, raw_scale, raw_df = self.dec(self.dyn(torch.cat([s, a_tilde], -1))).chunk(3, -1)
        nll = -log_student_t(o_next, loc, F.softplus(raw_scale) + 1e-3, F.softplus(raw_df) + 1)
        loss = (nll + betas[0] * kl_normal(mq, sq, mps, sps) + betas[1] * kl_normal(mpi, spi, mpa, spa)
                - betas[2] * log_normal(a_t, mpi, spi)).mean()
        return loss, s.detach()


def blas_library():
    for path in ("/etc/alternatives/libblas.so.3-x86_64-linux-gnu",
                 "/usr/lib/x86_64-linux-gnu/libblas.so.3"):
        if os.path.exists(path):
            return os.path.realpath(path)
    return "unknown"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", choices=sorted(PRESETS), default="paper")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    gen = torch.Generator().manual_seed(args.seed)
    cfg = PRESETS[args.preset]
    model = PhriModel(cfg["n_rc"], cfg["hidden"], gen)
    opt = TdAmsGrad(model.parameters(), lr=1e-4)
    B, T = cfg["batch"], 900
    obs = torch.randn(T, B, OBS)
    act = torch.randn(T, B, ACT)
    hs = torch.zeros(B, cfg["n_rc"], dtype=torch.complex64)
    ha = torch.zeros(B, cfg["n_rc"], dtype=torch.complex64)

    def step(t):
        nonlocal hs, ha
        opt.zero_grad(set_to_none=False)
        loss, s = model.loss(obs[t], obs[t + 1], act[t], hs, ha, (0.1, 0.1, 1.0))
        loss.backward()
        opt.step()
        with torch.no_grad():
            hs = model.rc_s.step(s, hs)
            ha = model.rc_a.step(act[t], ha)

    for t in range(5):
        step(t)
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < args.seconds:
        step(steps % (T - 1))
        steps += 1
    elapsed = time.perf_counter() - t0
    print(json.dumps({
        "impl": "pytorch", "preset": args.preset, "threads": args.threads,
        "torch": torch.__version__, "blas": blas_library(),
        "steps": steps, "ms_per_step": 1000 * elapsed / steps,
        "sample_steps_per_s": B * steps / elapsed,
    }))


if __name__ == "__main__":
    main()
