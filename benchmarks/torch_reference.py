#!/usr/bin/python3
"""PyTorch peer of the phri model (docs/model.md), timed for comparison with `phri bench`.

The same work as one `phri bench` step (flags +D+A+C): two complex reservoirs of N sparse
neurons, the eight FCNs (Linear, LayerNorm, ReLU; H hidden units), Normal heads and a
Student-t decoder, the loss of docs/model.md#loss and one td-AmsGrad step per time step
(docs/model.md#optimizer-td-amsgrad) over every trainable tensor, on random data of the
preset's shapes (obs 60, act 3, state 3, batch 44), in float32. Written to be as fast as
PyTorch allows on one CPU thread:

- All parameters live in one flat float32 buffer, their gradients in a second one (each tensor
  starts on a 256-element block, padding zero); the modules' parameters are views into them.
  td-AmsGrad keeps m, v and v_max as flat buffers too and steps every tensor at once with a
  fixed handful of in-place ops (under inference_mode): the per-tensor distance as float32
  sums of 256-element blocks added in double per tensor (torch.segment_reduce), the
  per-tensor moment weights broadcast over the blocks.
- --fcn function (the default): each FCN is one autograd.Function whose backward calls aten's
  own kernels and writes the parameter gradients straight into the flat gradient (the same
  bits as autograd, no accumulation, no zeroing); --fcn autograd: the FCNs as functional ops
  under autograd, which accumulates into the flat gradient.
- A reservoir keeps one complex buffer [h; u; 1] ([N + n_in + 1, B], neuron-major), so the
  input, recurrent and bias terms are one product with one [N, N + n_in + 1] complex matrix,
  stored as selected by --reservoir: `coo` (torch.sparse COO, mm; the default, the fastest at
  N = 1000), `index_add` (COO indices: gather the source rows, scale, index_add_), `csr`
  (torch.sparse_csr) or `dense`. The activation and leak are in-place ops on preallocated
  buffers under no_grad.
- No Python work per step beyond the model: data and noise are drawn before the timed loop,
  no .item() in the loop, the heads are slices of their FCN's output.

--check (benchmarks/torch_reference_checks.py) compares the flat optimizer with a plain
per-tensor td-AmsGrad on random gradients, each reservoir form with a dense complex step
written from the formulas, and the flat model's loss and gradients (both FCN modes) with those of the same modules holding ordinary
parameters, and the loss with one written with torch.distributions; it exits 1 on a mismatch.
--compare FORM[/MODE],... times variants alternately in one process (A, B, C, A, B, C ...)
for --rounds rounds and prints each one's rates and median.

Prints one JSON line: sample_steps_per_s, ms_per_step, cpu_ms_per_step, threads, the
variant, the torch version, the BLAS library that serves torch's sgemm_ (located in
/proc/self/maps, so LD_LIBRARY_PATH and the alternatives link both count), OpenBLAS's own
configuration line and kernel, and every BLAS library mapped.
"""
import argparse
import ctypes
import json
import math
import os
import statistics
import sys
import time
import warnings


def _argv_value(name, default):
    """--name VALUE or --name=VALUE from the command line, read before argparse runs."""
    for i, arg in enumerate(sys.argv):
        if arg == name and i + 1 < len(sys.argv):
            return sys.argv[i + 1]
        if arg.startswith(name + "="):
            return arg.split("=", 1)[1]
    return default


# OpenBLAS picks its kernels for the CPU when it loads (so before torch is imported) unless
# OPENBLAS_CORETYPE names them. An environment may pin it (this machine's sets Haswell: AVX2
# kernels on a CPU with AVX-512, about 1.4x slower GEMMs at these sizes). --blas-core auto
# (the default) drops an inherited OPENBLAS_CORETYPE so that OpenBLAS chooses as installed;
# keep leaves it; any other value is set.
INHERITED_CORETYPE = os.environ.get("OPENBLAS_CORETYPE")
if __name__ == "__main__":
    _core = _argv_value("--blas-core", "auto")
    if _core == "auto":
        os.environ.pop("OPENBLAS_CORETYPE", None)
    elif _core != "keep":
        os.environ["OPENBLAS_CORETYPE"] = _core

import torch  # noqa: E402  (after OPENBLAS_CORETYPE)
from torch import nn  # noqa: E402
import torch.nn.functional as F  # noqa: E402

warnings.filterwarnings("ignore", message="Sparse CSR tensor support")

PRESETS = {
    "paper": dict(n_rc=1000, hidden=100, batch=44),
    "quick": dict(n_rc=200, hidden=64, batch=44),
}
OBS, ACT, STATE, HISTORY = 60, 3, 3, 16
BETAS = (0.1, 0.1, 1.0)              # beta1, beta2, beta3 of the loss (docs/model.md#loss)
BLOCK = 256                          # td-AmsGrad's distance: float32 sums of 256 elements
RESERVOIR_FORMS = ("coo", "index_add", "csr", "dense")
DEFAULT_FORM = "coo"                 # the fastest at N = 1000 (docs/performance.md)
FCN_MODES = ("autograd", "function")
DEFAULT_FCN = "function"
LOG_2PI = math.log(2 * math.pi)
LOG_PI = math.log(math.pi)


# --- the BLAS actually loaded --------------------------------------------------------------
def _maps():
    """(start, end, path) of every file mapped into this process."""
    out = []
    with open("/proc/self/maps") as maps:
        for line in maps:
            parts = line.split(maxsplit=5)
            if len(parts) == 6 and parts[5].startswith("/"):
                start, end = (int(x, 16) for x in parts[0].split("-"))
                out.append((start, end, parts[5].strip()))
    return out


def blas_libraries():
    """Resolved paths of the BLAS libraries mapped into this process (as the loader found
    them: the alternatives link and LD_LIBRARY_PATH both count)."""
    found = []
    for _, _, path in _maps():
        name = os.path.basename(path)
        if any(k in name for k in ("libblas", "libopenblas", "libmkl", "libblis", "libcblas")):
            real = os.path.realpath(path)
            if real not in found:
                found.append(real)
    return found


def blas_in_use():
    """The library whose sgemm_ torch's matrix products call: the symbol as libtorch_cpu
    resolves it, located in the process's mappings."""
    maps = _maps()
    lib = next((p for _, _, p in maps if os.path.basename(p).startswith("libtorch_cpu")), None)
    if lib is None:
        return "unknown"
    try:
        addr = ctypes.cast(ctypes.CDLL(lib).sgemm_, ctypes.c_void_p).value
    except (OSError, AttributeError):
        return "unknown"
    return next((os.path.realpath(p) for start, end, p in maps if start <= addr < end),
                "unknown")


def blas_config(path):
    """OpenBLAS's own description of itself (version, build, the kernel it picked), if the
    library is OpenBLAS; "" otherwise."""
    try:
        lib = ctypes.CDLL(path)
        config, core = lib.openblas_get_config, lib.openblas_get_corename
    except (OSError, AttributeError):
        return ""
    config.restype = core.restype = ctypes.c_char_p
    return f"{config().decode().strip()}, core {core().decode()}"


def set_blas_threads(n):
    """OpenBLAS keeps its own thread pool, which torch.set_num_threads does not size."""
    for path in blas_libraries():
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        fn = getattr(lib, "openblas_set_num_threads", None)
        if fn is not None:
            fn(ctypes.c_int(n))


# --- flat parameters ------------------------------------------------------------------------
def fcn(n_in, hidden, n_out):
    """docs/model.md#fcn, with nn.Sequential indices 0 … 6."""
    return nn.Sequential(nn.Linear(n_in, hidden), nn.LayerNorm(hidden), nn.ReLU(),
                         nn.Linear(hidden, hidden), nn.LayerNorm(hidden), nn.ReLU(),
                         nn.Linear(hidden, n_out))


class FlatParameters:
    """Every parameter of `modules` (in order) as a view into one flat buffer `theta`, each
    gradient as a view into `grad`; every tensor starts on a BLOCK boundary."""

    def __init__(self, modules):
        self.names, self.sizes, self.offsets = [], [], []
        entries = []
        size = 0
        for prefix, module in modules:
            for name, p in module.named_parameters():
                entries.append((module, name, p))
                self.names.append(f"{prefix}.{name}")
                self.sizes.append(p.numel())
                self.offsets.append(size)
                size += -(-p.numel() // BLOCK) * BLOCK
        self.size = size
        self.theta = torch.zeros(size)
        self.grad = torch.zeros(size)
        self.params = []
        for (module, name, p), offset in zip(entries, self.offsets):
            view = self.theta[offset:offset + p.numel()].view(p.shape)
            view.copy_(p.detach())
            layer_name, attr = name.rsplit(".", 1)
            layer = module.get_submodule(layer_name)
            param = nn.Parameter(view)
            param.grad = self.grad[offset:offset + p.numel()].view(p.shape)
            setattr(layer, attr, param)
            self.params.append(param)
        # Block b belongs to tensor block_tensor[b]; blocks_per_tensor for segment sums.
        blocks = [-(-n // BLOCK) for n in self.sizes]
        self.blocks_per_tensor = torch.tensor(blocks, dtype=torch.long)
        self.block_tensor = torch.repeat_interleave(
            torch.arange(len(blocks)), self.blocks_per_tensor)
        self.n_blocks = size // BLOCK


class FlatTdAmsGrad:
    """docs/model.md#optimizer-td-amsgrad over a FlatParameters: each tensor keeps its own
    W and distance; m, v, v_max are flat; k is common (every tensor steps every time)."""

    def __init__(self, flat, lr=1e-4, beta1=0.9, beta2=0.999, eps=1e-8, k_dof=1.0, decay=0.999,
                 zero_grad=True):
        self.flat, self.zero_grad = flat, zero_grad
        self.lr, self.b1, self.b2, self.eps, self.decay = lr, beta1, beta2, eps, decay
        n = flat.size
        self.m = torch.zeros(n)
        self.v = torch.zeros(n)
        self.v_max = torch.zeros(n)
        self.tmp = torch.empty(n)
        self.tmp2 = torch.empty(n)
        d = torch.tensor(flat.sizes, dtype=torch.float64)
        self.nu = k_dof * d
        self.d_plus_nu = d + self.nu
        self.W = torch.full((len(flat.sizes),), beta1 / (1 - beta1), dtype=torch.float64)
        self.k = 0
        self.block_sums = torch.empty(flat.n_blocks)
        nb = flat.n_blocks
        self.shape2 = (nb, BLOCK)
        # Preallocated per-tensor scratch (double) and the moment weights per block (float).
        t = len(flat.sizes)
        self.dist = torch.empty(t, dtype=torch.float64)
        self.w = torch.empty(t, dtype=torch.float64)
        self.denom = torch.empty(t, dtype=torch.float64)
        self.weights = torch.empty(t, 2, dtype=torch.float64)
        self.weights32 = torch.empty(t, 2)
        self.block_weights = torch.empty(nb, 2)

    @torch.inference_mode()
    def step(self):
        theta, g = self.flat.theta, self.flat.grad
        m, v, v_max, tmp, tmp2 = self.m, self.v, self.v_max, self.tmp, self.tmp2
        self.k += 1
        k = self.k
        # Distance with m, v from before this step: float32 block sums, added in double.
        torch.sub(g, m, out=tmp)
        tmp.mul_(tmp)
        torch.add(v, self.eps, out=tmp2)
        tmp.div_(tmp2)
        torch.sum(tmp.view(self.shape2), 1, out=self.block_sums)
        dist = torch.segment_reduce(self.block_sums.double(), "sum",
                                    lengths=self.flat.blocks_per_tensor)
        # w = (d + nu) / (nu + dist); beta_w = W / (W + w), 1 - beta_w = w / (W + w).
        torch.add(dist, self.nu, out=self.dist)
        torch.div(self.d_plus_nu, self.dist, out=self.w)
        torch.add(self.W, self.w, out=self.denom)
        torch.div(self.W, self.denom, out=self.weights[:, 0])
        torch.div(self.w, self.denom, out=self.weights[:, 1])
        torch.mul(self.denom, self.b1, out=self.W)
        self.weights32.copy_(self.weights)
        torch.index_select(self.weights32, 0, self.flat.block_tensor, out=self.block_weights)
        m2, g2 = m.view(self.shape2), g.view(self.shape2)
        m2.mul_(self.block_weights[:, 0:1]).addcmul_(g2, self.block_weights[:, 1:2])
        v.mul_(self.b2).addcmul_(g, g, value=1 - self.b2)
        v_max.mul_(self.decay)
        torch.maximum(v_max, v, out=v_max)
        # Both sides times c = sqrt(1 - beta2^k): one division per element.
        c = math.sqrt(1 - self.b2 ** k)
        torch.sqrt(v_max, out=tmp)
        tmp.add_(self.eps * c)
        theta.addcdiv_(m, tmp, value=-self.lr / (1 - self.b1 ** k) * c)
        if self.zero_grad:
            g.zero_()


class PerTensorTdAmsGrad:
    """td-AmsGrad written straight from docs/model.md, one tensor at a time (for --check)."""

    def __init__(self, tensors, lr=1e-4, beta1=0.9, beta2=0.999, eps=1e-8, k_dof=1.0,
                 decay=0.999):
        self.tensors = tensors
        self.lr, self.b1, self.b2, self.eps, self.k_dof, self.decay = \
            lr, beta1, beta2, eps, k_dof, decay
        self.state = [dict(m=torch.zeros_like(p), v=torch.zeros_like(p),
                           v_max=torch.zeros_like(p), W=beta1 / (1 - beta1), k=0)
                      for p in tensors]

    def step(self, grads):
        for p, g, st in zip(self.tensors, grads, self.state):
            st["k"] += 1
            k = st["k"]
            d = p.numel()
            nu = self.k_dof * d
            dist = float((((g - st["m"]) ** 2) / (st["v"] + self.eps)).double().sum())
            w = (d + nu) / (nu + dist)
            beta_w = st["W"] / (st["W"] + w)
            one_minus = w / (st["W"] + w)
            st["W"] = self.b1 * (st["W"] + w)
            st["m"] = beta_w * st["m"] + one_minus * g
            st["v"] = self.b2 * st["v"] + (1 - self.b2) * g * g
            st["v_max"] = torch.maximum(self.decay * st["v_max"], st["v"])
            m_hat = st["m"] / (1 - self.b1 ** k)
            v_hat = st["v_max"] / (1 - self.b2 ** k)
            p -= self.lr * m_hat / (v_hat.sqrt() + self.eps)


# --- reservoirs -----------------------------------------------------------------------------
def draw_reservoir(n, n_in, gen):
    """docs/model.md#drawing-a-reservoir (CRC), with torch's generator instead of phri's:
    w_in [n_in, n], w_rc [n, n], b [n] complex, gamma [n] complex; row = source."""
    p = n ** -0.9

    def sparse(rows, cols):
        mask = torch.rand(rows, cols, generator=gen) < p
        re = (torch.rand(rows, cols, generator=gen) * 2 - 1) * mask
        im = (torch.rand(rows, cols, generator=gen) * 2 - 1) * mask
        return torch.complex(re, im)

    w_in = sparse(n_in, n)
    for i in range(n_in):  # the dead-input guard
        if not bool((w_in[i] != 0).any()):
            j = int(torch.randint(n, (1,), generator=gen))
            w_in[i, j] = torch.complex(torch.rand(1, generator=gen) * 2 - 1,
                                       torch.rand(1, generator=gen) * 2 - 1)[0]
    w_rc = sparse(n, n)
    b = sparse(1, n)[0]
    mag = 1 - torch.rand(n, generator=gen, dtype=torch.float64)
    phase = torch.rand(n, generator=gen, dtype=torch.float64) * torch.arccos(mag / 2)
    gamma = torch.polar(mag, phase)
    with torch.inference_mode():
        radius = float(torch.linalg.eigvals(w_rc.to(torch.complex128)).abs().max())
    if radius > 0:
        w_rc = (w_rc.to(torch.complex128) * (0.9 / radius)).to(torch.complex64)
    w_in = w_in / (1 + n_in)
    b = b / (1 + n_in)
    gamma = gamma.to(torch.complex64)
    while bool((1 - gamma.to(torch.complex128)).abs().ge(1).any()):  # gamma in float
        bad = (1 - gamma.to(torch.complex128)).abs().ge(1)
        im = torch.where(bad, torch.nextafter(gamma.imag, torch.zeros(())), gamma.imag)
        gamma = torch.complex(gamma.real, im)
    return w_in, w_rc, b, gamma


class Reservoir:
    """A complex reservoir stepping B trajectories at once, neuron-major. `z` holds
    [h; u; 1] ([N + n_in + 1, B] complex); x = A·z with A = [w_rcᵀ | w_inᵀ | b] in `form`;
    `real` ([N, B]) is Re(h), contiguous, the feature FCN's input (transposed view)."""

    def __init__(self, w_in, w_rc, b, gamma, batch, form):
        n, n_in = w_rc.shape[0], w_in.shape[0]
        self.n, self.n_in, self.form = n, n_in, form
        a = torch.cat([w_rc.t(), w_in.t(), b[:, None]], 1)   # [N, N + n_in + 1], target rows
        if form == "dense":
            self.a = a.contiguous()
        elif form == "csr":
            self.a = a.to_sparse_csr()
        elif form in ("coo", "index_add"):
            self.a = a.to_sparse().coalesce()
            idx = self.a.indices()
            self.dst, self.src = idx[0].contiguous(), idx[1].contiguous()
            self.values = self.a.values()[:, None].contiguous()
            self.gathered = torch.empty(self.values.shape[0], batch, dtype=torch.complex64)
        else:
            raise ValueError(form)
        self.z = torch.zeros(n + n_in + 1, batch, dtype=torch.complex64)
        self.h = self.z[:n]
        self.u = self.z[n:n + n_in]
        self.x = torch.zeros(n, batch, dtype=torch.complex64)
        self.x_real = torch.view_as_real(self.x)
        self.r = torch.empty(n, batch)
        self.c = torch.empty(n, batch)
        self.gamma = gamma[:, None].contiguous()
        self.real = torch.zeros(n, batch)
        self.reset()

    def reset(self):
        self.z.zero_()
        self.z[-1] = 1
        self.real.zero_()

    @torch.no_grad()
    def step(self, u):
        """h ← h + γ·(act(x) − h), x = w_inᵀu + w_rcᵀh + b, act(x) = x·tanh(|x|)/|x|."""
        self.u.copy_(u.t())
        x = self.x
        if self.form == "index_add":
            torch.index_select(self.z, 0, self.src, out=self.gathered)
            self.gathered.mul_(self.values)
            x.zero_()
            x.index_add_(0, self.dst, self.gathered)
        else:  # (torch 1.13's CSR addmm with beta=0 still adds 0·x: NaN from a stale x)
            torch.mm(self.a, self.z, out=x)
        r, c = self.r, self.c
        torch.abs(x, out=r)
        r.clamp_min_(1e-30)                  # act(0) = 0: tanh(r)/r = 1 there, x = 0
        torch.tanh(r, out=c)
        c.div_(r)
        x.mul_(c)
        x.sub_(self.h)
        x.mul_(self.gamma)
        self.h.add_(x)
        self.real.copy_(self.h.real)


def reservoir_formula_step(w_in, w_rc, b, gamma, u, h):
    """The update of docs/model.md#update written out densely, batch-major (for --check)."""
    x = u.to(torch.complex64) @ w_in + h @ w_rc + b
    act = torch.polar(torch.tanh(x.abs()), x.angle())
    return h + gamma * (act - h)


# --- the model ------------------------------------------------------------------------------
def normal_terms(out, d):
    """A Normal head's [mean | raw scale]: mean, sigma = softplus(raw) + 1e-3."""
    return out[:, :d], F.softplus(out[:, d:]) + 1e-3


class FcnFunction(torch.autograd.Function):
    """One FCN as a single autograd node (--fcn function): the forward of `run`, and a
    backward from aten's own kernels (mm, threshold_backward, native_layer_norm_backward)
    that writes every parameter gradient straight into its view of the flat gradient
    (gradients bit-identical to autograd's, checked by --check). `anchor` is a scalar that
    requires grad, so that the node is recorded even when x does not."""

    @staticmethod
    def forward(ctx, x, anchor, params, grads, hidden):
        w0, b0, g1, c1, w3, b3, g4, c4, w6, b6 = params
        shape = [hidden]
        h1 = torch.addmm(b0, x, w0.t())
        a1, mean1, rstd1 = torch.native_layer_norm(h1, shape, g1, c1, 1e-5)
        a1.relu_()
        h2 = torch.addmm(b3, a1, w3.t())
        a2, mean2, rstd2 = torch.native_layer_norm(h2, shape, g4, c4, 1e-5)
        a2.relu_()
        ctx.save_for_backward(x, h1, mean1, rstd1, a1, h2, mean2, rstd2, a2)
        ctx.params, ctx.grads, ctx.shape = params, grads, shape
        return torch.addmm(b6, a2, w6.t())

    @staticmethod
    def backward(ctx, grad_out):
        x, h1, mean1, rstd1, a1, h2, mean2, rstd2, a2 = ctx.saved_tensors
        w0, _, g1, c1, w3, _, g4, c4, w6, _ = ctx.params
        gw0, gb0, gg1, gc1, gw3, gb3, gg4, gc4, gw6, gb6 = ctx.grads
        aten, shape, mask = torch.ops.aten, ctx.shape, [True, True, True]
        torch.mm(grad_out.t(), a2, out=gw6)
        torch.sum(grad_out, 0, out=gb6)
        g = aten.threshold_backward(torch.mm(grad_out, w6), a2, 0)
        g, gg, gc = aten.native_layer_norm_backward(g, h2, shape, mean2, rstd2, g4, c4, mask)
        gg4.copy_(gg)
        gc4.copy_(gc)
        torch.mm(g.t(), a1, out=gw3)
        torch.sum(g, 0, out=gb3)
        g = aten.threshold_backward(torch.mm(g, w3), a1, 0)
        g, gg, gc = aten.native_layer_norm_backward(g, h1, shape, mean1, rstd1, g1, c1, mask)
        gg1.copy_(gg)
        gc1.copy_(gc)
        torch.mm(g.t(), x, out=gw0)
        torch.sum(g, 0, out=gb0)
        grad_x = torch.mm(g, w0) if ctx.needs_input_grad[0] else None
        return grad_x, None, None, None, None


class PhriModel(nn.Module):
    """The eight FCNs of docs/model.md#modules (checkpoint order), flat or with ordinary
    parameters (flat=False, for --check)."""

    ORDER = ("feat_s", "feat_a", "prior_s", "enc_s", "prior_a", "policy", "dyn", "dec")

    def __init__(self, n_rc, hidden, flat=True, fcn_mode="autograd"):
        super().__init__()
        self.hidden = hidden
        self.fcn_mode = fcn_mode
        self.feat_s = fcn(n_rc, hidden, HISTORY)
        self.feat_a = fcn(n_rc, hidden, HISTORY)
        self.prior_s = fcn(HISTORY, hidden, 2 * STATE)
        self.enc_s = fcn(OBS + HISTORY, hidden, 2 * STATE)
        self.prior_a = fcn(HISTORY, hidden, 2 * ACT)
        self.policy = fcn(STATE + HISTORY, hidden, 2 * ACT)
        self.dyn = fcn(STATE + ACT, hidden, STATE)
        self.dec = fcn(STATE, hidden, 3 * OBS)
        self.flat = FlatParameters([(n, getattr(self, n)) for n in self.ORDER]) if flat else None
        self.layers = {n: self._layer_params(getattr(self, n)) for n in self.ORDER}
        if fcn_mode == "function":
            self.anchor = torch.zeros((), requires_grad=True)
            self.data = {n: tuple(p.detach() for p in ps) for n, ps in self.layers.items()}
            self.grads = {n: tuple(p.grad for p in ps) for n, ps in self.layers.items()}

    @staticmethod
    def _layer_params(seq):
        return (seq[0].weight, seq[0].bias, seq[1].weight, seq[1].bias,
                seq[3].weight, seq[3].bias, seq[4].weight, seq[4].bias,
                seq[6].weight, seq[6].bias)

    def run(self, name, x):
        if self.fcn_mode == "function":
            return FcnFunction.apply(x, self.anchor, self.data[name], self.grads[name],
                                     self.hidden)
        w0, b0, g1, c1, w3, b3, g4, c4, w6, b6 = self.layers[name]
        shape = (self.hidden,)
        x = torch.relu_(F.layer_norm(F.linear(x, w0, b0), shape, g1, c1))
        x = torch.relu_(F.layer_norm(F.linear(x, w3, b3), shape, g4, c4))
        return F.linear(x, w6, b6)

    def loss(self, hs_real, ha_real, o_t, o_next, a_t, eps_s, eps_a):
        """L_t of docs/model.md#loss (+D+A): batch mean of the Student-t NLL, β1·KL of the
        state, β2·KL of the policy and −β3·ln π(a_t); returns it and the sampled s_t."""
        b1, b2, b3 = BETAS
        f_s = self.run("feat_s", hs_real.t())
        f_a = self.run("feat_a", ha_real.t())
        mp_s, sp_s = normal_terms(self.run("prior_s", f_s), STATE)
        mq, sq = normal_terms(self.run("enc_s", torch.cat([o_t, f_s], 1)), STATE)
        s = torch.addcmul(mq, sq, eps_s)
        mp_a, sp_a = normal_terms(self.run("prior_a", f_a), ACT)
        mpi, spi = normal_terms(self.run("policy", torch.cat([s, f_a], 1)), ACT)
        a_tilde = torch.addcmul(mpi, spi, eps_a)
        out = self.run("dec", self.run("dyn", torch.cat([s, a_tilde], 1)))
        loc = out[:, :OBS]
        scale = F.softplus(out[:, OBS:2 * OBS]) + 1e-3
        df = F.softplus(out[:, 2 * OBS:]) + 1
        # −ln StudentT = lnΓ(ν/2) − lnΓ((ν+1)/2) + ½ln(νπ) + ln σ + (ν+1)/2·ln(1 + z²/ν)
        z = (o_next - loc) / scale
        half_df1 = (df + 1) * 0.5
        nll = (torch.lgamma(df * 0.5) - torch.lgamma(half_df1) + 0.5 * torch.log(df)
               + torch.log(scale) + half_df1 * torch.log1p(z * z / df)).sum()
        # KL(N(mq, sq) ‖ N(mp, sp)) = ln(sp/sq) + (sq² + (mq − mp)²)/(2 sp²) − ½
        dm_s, dm_a = mq - mp_s, mpi - mp_a
        kl_s = (torch.log(sp_s / sq) + (sq * sq + dm_s * dm_s) / (2 * sp_s * sp_s)).sum()
        kl_a = (torch.log(sp_a / spi) + (spi * spi + dm_a * dm_a) / (2 * sp_a * sp_a)).sum()
        # −ln N(a; μ, σ) = ½z² + ln σ + ½ln 2π
        za = (a_t - mpi) / spi
        nlp = (0.5 * za * za + torch.log(spi)).sum()
        batch = o_t.shape[0]
        const = (OBS * 0.5 * LOG_PI - (b1 * STATE + b2 * ACT) * 0.5
                 + b3 * ACT * 0.5 * LOG_2PI)
        loss = (nll + b1 * kl_s + b2 * kl_a + b3 * nlp) / batch + const
        return loss, s


# --- training steps -------------------------------------------------------------------------
class Trainer:
    """One td-AmsGrad step per time step on random data. A variant is (reservoir form, FCN
    mode); each FCN mode has its own model and optimizer, each form its own reservoirs (the
    same drawn matrices in every form)."""

    def __init__(self, cfg, seed, variants, steps=900):
        gen = torch.Generator().manual_seed(seed)
        n, batch = cfg["n_rc"], cfg["batch"]
        self.batch, self.steps = batch, steps
        self.models = {}
        for mode in sorted({m for _, m in variants}):
            torch.manual_seed(seed)  # the same initial FCNs in every mode
            model = PhriModel(n, cfg["hidden"], fcn_mode=mode)
            # FcnFunction writes every gradient; autograd accumulates into zeroed ones.
            opt = FlatTdAmsGrad(model.flat, lr=1e-4, zero_grad=(mode == "autograd"))
            self.models[mode] = (model, opt)
        rs, ra = draw_reservoir(n, STATE, gen), draw_reservoir(n, ACT, gen)
        self.reservoirs = {f: (Reservoir(*rs, batch, f), Reservoir(*ra, batch, f))
                           for f in sorted({f for f, _ in variants})}
        self.obs = torch.randn(steps, batch, OBS, generator=gen)
        self.act = torch.randn(steps, batch, ACT, generator=gen)
        self.eps_s = torch.randn(steps, batch, STATE, generator=gen)
        self.eps_a = torch.randn(steps, batch, ACT, generator=gen)
        self.loss_sum = torch.zeros((), dtype=torch.float64)
        self.t = 0

    def run(self, variant, n_steps):
        form, mode = variant
        rc_s, rc_a = self.reservoirs[form]
        model, opt = self.models[mode]
        obs, act, eps_s, eps_a = self.obs, self.act, self.eps_s, self.eps_a
        last = self.steps - 1
        t = self.t
        if t == 0:
            rc_s.reset()
            rc_a.reset()
        for _ in range(n_steps):
            loss, s = model.loss(rc_s.real, rc_a.real, obs[t], obs[t + 1], act[t],
                                 eps_s[t], eps_a[t])
            loss.backward()
            opt.step()
            self.loss_sum += loss.detach()
            rc_s.step(s.detach())
            rc_a.step(act[t])
            t += 1
            if t == last:  # a new batch: reservoirs from zero
                t = 0
                rc_s.reset()
                rc_a.reset()
        self.t = t

    def timed(self, variant, seconds):
        """Steps for at least `seconds`, in chunks of 10; returns (steps, wall seconds, CPU
        seconds of the process)."""
        steps, t0, c0 = 0, time.perf_counter(), time.process_time()
        while True:
            self.run(variant, 10)
            steps += 10
            elapsed = time.perf_counter() - t0
            if elapsed >= seconds:
                return steps, elapsed, time.process_time() - c0


# --- main -----------------------------------------------------------------------------------
def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", choices=sorted(PRESETS), default="paper")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--reservoir", choices=RESERVOIR_FORMS, default=DEFAULT_FORM,
                    help="how the reservoir product is stored (default: %(default)s)")
    ap.add_argument("--fcn", choices=FCN_MODES, default=DEFAULT_FCN,
                    help="autograd: the FCNs as functional ops under autograd; function: each "
                         "FCN one autograd.Function (default: %(default)s)")
    ap.add_argument("--blas-core", default="auto", metavar="CORE",
                    help="OpenBLAS kernels: auto (its own choice for the CPU, over an "
                         "inherited OPENBLAS_CORETYPE), keep (OPENBLAS_CORETYPE as inherited) "
                         "or an OPENBLAS_CORETYPE value")
    ap.add_argument("--check", action="store_true",
                    help="run the correctness checks and exit (1 on a mismatch)")
    ap.add_argument("--compare", metavar="FORMS",
                    help="comma-separated variants FORM[/MODE] timed alternately in one "
                         "process, e.g. coo,index_add,csr,dense or coo/autograd,coo/function; "
                         "with --rounds")
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    set_blas_threads(args.threads)

    if args.check:
        import torch_reference_checks  # noqa: E402  (beside this file)
        results = torch_reference_checks.run(sys.modules[__name__], args.seed)
        print(json.dumps({"check": results}))
        sys.exit(0 if all(results.values()) else 1)

    cfg = PRESETS[args.preset]
    if args.compare:
        variants = []
        for item in args.compare.split(","):
            form, _, mode = item.partition("/")
            if form not in RESERVOIR_FORMS or (mode or args.fcn) not in FCN_MODES:
                ap.error(f"unknown variant {item}: FORM[/MODE], FORM one of "
                         f"{', '.join(RESERVOIR_FORMS)}, MODE one of {', '.join(FCN_MODES)}")
            variants.append((form, mode or args.fcn))
    else:
        variants = [(args.reservoir, args.fcn)]
    trainer = Trainer(cfg, args.seed, variants)
    for v in variants:
        trainer.run(v, 5)  # warm-up of each variant
    blas = blas_in_use()
    common = {"impl": "pytorch", "preset": args.preset, "threads": args.threads,
              "torch": torch.__version__, "blas": blas, "blas_config": blas_config(blas),
              "blas_mapped": blas_libraries(),
              "openblas_coretype": os.environ.get("OPENBLAS_CORETYPE"),
              "openblas_coretype_inherited": INHERITED_CORETYPE}
    batch = cfg["batch"]
    if not args.compare:
        steps, elapsed, cpu = trainer.timed(variants[0], args.seconds)
        print(json.dumps(dict(common, reservoir=args.reservoir, fcn=args.fcn, steps=steps,
                              ms_per_step=1000 * elapsed / steps,
                              cpu_ms_per_step=1000 * cpu / steps,
                              sample_steps_per_s=batch * steps / elapsed)))
        return
    names = [f"{f}/{m}" for f, m in variants]
    rates = {n: [] for n in names}
    cpu_ms = {n: [] for n in names}
    for _ in range(args.rounds):
        for n, v in zip(names, variants):
            steps, elapsed, cpu = trainer.timed(v, args.seconds)
            rates[n].append(batch * steps / elapsed)
            cpu_ms[n].append(1000 * cpu / steps)
    med = {n: statistics.median(r) for n, r in rates.items()}
    best = max(names, key=lambda n: med[n])
    print(json.dumps(dict(common, seconds=args.seconds, rounds=args.rounds, fastest=best,
                          variants={n: {"sample_steps_per_s": rates[n], "median": med[n],
                                        "ratio_to_fastest": med[n] / med[best],
                                        "cpu_ms_per_step": cpu_ms[n],
                                        "cpu_ms_per_step_median": statistics.median(cpu_ms[n])}
                                    for n in names})))


if __name__ == "__main__":
    main()
