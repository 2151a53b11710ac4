"""--check of benchmarks/torch_reference.py: the peer's flat optimizer, reservoir forms and
flat model against plain PyTorch written from the formulas (docs/model.md).

Each check takes the peer module (torch_reference, already imported with its BLAS settings)
and a seed, prints its first mismatches to stderr and returns whether there were none.
"""
import sys

import torch
import torch.nn.functional as F


def run(peer, seed):
    """{optimizer, reservoirs, model}: whether each check found no mismatch."""
    return {"optimizer": check_optimizer(peer, seed),
            "reservoirs": check_reservoirs(peer, seed),
            "model": check_model(peer, seed)}


def close(a, b, rtol, atol):
    return bool(torch.allclose(a, b, rtol=rtol, atol=atol))


class Failures:
    """Counts a check's mismatches and prints the first few."""

    def __init__(self, limit=5):
        self.count, self.limit = 0, limit

    def __call__(self, message):
        self.count += 1
        if self.count <= self.limit:
            print(f"check: {message}", file=sys.stderr)

    @property
    def ok(self):
        if self.count > self.limit:
            print(f"check: … {self.count - self.limit} more", file=sys.stderr)
        return self.count == 0


def check_optimizer(peer, seed):
    """Four steps of FlatTdAmsGrad against PerTensorTdAmsGrad on the same random gradients
    (one of them an outlier), from zero state."""
    gen = torch.Generator().manual_seed(seed)
    model = peer.PhriModel(50, 16)
    flat = model.flat
    opt = peer.FlatTdAmsGrad(flat, lr=1e-3)
    plain = [p.detach().clone() for p in flat.params]
    ref = peer.PerTensorTdAmsGrad(plain, lr=1e-3)
    fail = Failures()
    for step in range(4):
        grads = [torch.randn(p.shape, generator=gen) * (0.1 * (1 + step)) for p in plain]
        if step == 2:
            grads[0] = grads[0] * 100
        for p, g in zip(flat.params, grads):
            p.grad.copy_(g)
        opt.step()
        ref.step(grads)
        for i, (p, q, st) in enumerate(zip(flat.params, plain, ref.state)):
            off, n = flat.offsets[i], flat.sizes[i]
            pairs = [("θ", p.detach(), q, 1e-9),
                     ("m", opt.m[off:off + n].view(p.shape), st["m"], 1e-12),
                     ("v", opt.v[off:off + n].view(p.shape), st["v"], 1e-15),
                     ("v_max", opt.v_max[off:off + n].view(p.shape), st["v_max"], 1e-15)]
            for what, a, b, atol in pairs:
                if not close(a, b, 2e-5, atol):
                    fail(f"td-AmsGrad step {step + 1}, {what} of {flat.names[i]}: "
                         f"max |flat − per-tensor| {float((a - b).abs().max()):.3g}")
            if abs(float(opt.W[i]) - st["W"]) > 1e-9 * abs(st["W"]):
                fail(f"td-AmsGrad step {step + 1}, W of {flat.names[i]}")
        if float(flat.grad.abs().max()) != 0:
            fail("the flat gradient is not zeroed by the step")
    pad = torch.ones(flat.size, dtype=torch.bool)
    for off, n in zip(flat.offsets, flat.sizes):
        pad[off:off + n] = False
    if bool(flat.theta[pad].ne(0).any()) or bool(opt.m[pad].ne(0).any()):
        fail("the padding between tensors moved")
    return fail.ok


def check_reservoirs(peer, seed, n=200, batch=5, steps=30):
    """Every reservoir form against the update written densely from the formulas."""
    gen = torch.Generator().manual_seed(seed)
    drawn = peer.draw_reservoir(n, peer.STATE, gen)
    w_in, w_rc, b, gamma = drawn
    us = torch.randn(steps, batch, peer.STATE, generator=gen)
    h = torch.zeros(batch, n, dtype=torch.complex64)
    fail = Failures()
    res = {f: peer.Reservoir(*drawn, batch, f) for f in peer.RESERVOIR_FORMS}
    for t in range(steps):
        h = peer.reservoir_formula_step(w_in, w_rc, b, gamma, us[t], h)
        for f, r in res.items():
            r.step(us[t])
    for f, r in res.items():
        err = float((r.h.t() - h).abs().max())
        if err > 1e-5 or not torch.equal(r.real, r.h.real):
            fail(f"reservoir form {f}: max |h − formula| {err:.3g}")
    if not bool((1 - gamma.to(torch.complex128)).abs().lt(1).all()):
        fail("a leak with |1 − γ| ≥ 1")
    return fail.ok


def check_model(peer, seed):
    """The flat model's loss and gradients, in both FCN modes, against the same modules with
    ordinary parameters, and its loss against one written with torch.distributions."""
    gen = torch.Generator().manual_seed(seed)
    n, batch = 50, 7
    plain = peer.PhriModel(n, 16, flat=False)
    obs, act, state = peer.OBS, peer.ACT, peer.STATE
    args = (torch.randn(n, batch, generator=gen), torch.randn(n, batch, generator=gen),
            torch.randn(batch, obs, generator=gen), torch.randn(batch, obs, generator=gen),
            torch.randn(batch, act, generator=gen), torch.randn(batch, state, generator=gen),
            torch.randn(batch, act, generator=gen))
    ref, _ = plain.loss(*args)
    ref.backward()
    fail = Failures()
    for mode in peer.FCN_MODES:
        model = peer.PhriModel(n, 16, fcn_mode=mode)
        with torch.no_grad():
            model.flat.grad.normal_()  # FcnFunction must overwrite, not add
            if mode == "autograd":
                model.flat.grad.zero_()
        model.load_state_dict(plain.state_dict())
        loss, _ = model.loss(*args)
        loss.backward()
        if not close(loss.detach(), ref.detach(), 1e-6, 1e-6):
            fail(f"{mode}: loss {float(loss)} of the flat model against {float(ref)}")
        flat = model.flat
        for i, (name, q) in enumerate(plain.named_parameters()):
            off, size = flat.offsets[i], flat.sizes[i]
            g = flat.grad[off:off + size].view(q.shape)
            if name != flat.names[i] or not close(g, q.grad, 1e-5, 1e-7) or \
                    flat.params[i].grad.data_ptr() != g.data_ptr():
                fail(f"{mode}: gradient of {name}")
    # The loss written without shortcuts: −ln p(o') + β1 KL_s + β2 KL_a − β3 ln π(a), mean.
    hs, ha, o_t, o_next, a_t, e_s, e_a = args
    dist = torch.distributions

    def normal(out, d):
        return dist.Normal(out[:, :d], F.softplus(out[:, d:]) + 1e-3)

    with torch.no_grad():
        f_s, f_a = plain.run("feat_s", hs.t()), plain.run("feat_a", ha.t())
        p_s = normal(plain.run("prior_s", f_s), peer.STATE)
        q_s = normal(plain.run("enc_s", torch.cat([o_t, f_s], 1)), peer.STATE)
        s = q_s.mean + q_s.stddev * e_s
        p_a = normal(plain.run("prior_a", f_a), peer.ACT)
        pi = normal(plain.run("policy", torch.cat([s, f_a], 1)), peer.ACT)
        a_tilde = pi.mean + pi.stddev * e_a
        out = plain.run("dec", plain.run("dyn", torch.cat([s, a_tilde], 1)))
        st = dist.StudentT(F.softplus(out[:, 2 * peer.OBS:]) + 1, out[:, :peer.OBS],
                           F.softplus(out[:, peer.OBS:2 * peer.OBS]) + 1e-3)
        per_row = (-st.log_prob(o_next).sum(1)
                   + peer.BETAS[0] * dist.kl_divergence(q_s, p_s).sum(1)
                   + peer.BETAS[1] * dist.kl_divergence(pi, p_a).sum(1)
                   - peer.BETAS[2] * pi.log_prob(a_t).sum(1))
        want = float(per_row.double().mean())
    if abs(float(ref) - want) > 1e-5 * max(1.0, abs(want)):
        fail(f"loss {float(ref)} against torch.distributions {want}")
    return fail.ok
