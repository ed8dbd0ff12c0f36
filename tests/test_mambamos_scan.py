"""The chunked selective scan equals the sequential reference (outputs and gradients)."""

from __future__ import annotations

import pytest
import torch

from mambamos.ops.selective_scan import (
    scan_backend,
    selective_scan,
    selective_scan_chunked,
    selective_scan_sequential,
)

TOL = {torch.float64: 1e-4, torch.float32: 1e-3}


def make_inputs(length, dtype, batch=2, dim=3, state=4, seed=0, grouped=False, delta_scale=0.5):
    gen = torch.Generator().manual_seed(seed)

    def rand(*shape):
        return torch.randn(*shape, generator=gen, dtype=dtype)

    bc_shape = (batch, 1, state, length) if grouped else (batch, state, length)
    tensors = dict(
        u=rand(batch, dim, length),
        delta=rand(batch, dim, length) * delta_scale,
        A=-torch.exp(rand(dim, state)),
        B=rand(*bc_shape),
        C=rand(*bc_shape),
        D=rand(dim),
        z=rand(batch, dim, length),
        delta_bias=rand(dim),
    )
    return {k: v.requires_grad_() for k, v in tensors.items()}


def relative_error(ref: torch.Tensor, got: torch.Tensor) -> float:
    scale = ref.norm().item()
    diff = (ref - got).norm().item()
    return diff / scale if scale > 1e-12 else diff


def compare(length, dtype, use_z, use_d, **kwargs):
    x = make_inputs(length, dtype, **kwargs)
    args = (x["u"], x["delta"], x["A"], x["B"], x["C"])
    extra = dict(
        D=x["D"] if use_d else None,
        z=x["z"] if use_z else None,
        delta_bias=x["delta_bias"],
        delta_softplus=True,
    )
    ref = selective_scan_sequential(*args, **extra)
    got = selective_scan_chunked(*args, **extra, chunk=16, block=128)
    assert got.shape == ref.shape == (x["u"].shape[0], x["u"].shape[1], length)
    assert relative_error(ref, got) < TOL[dtype]
    grad_out = torch.randn_like(ref)
    inputs = [x[k] for k in ("u", "delta", "A", "B", "C", "delta_bias")]
    inputs += [x["D"]] if use_d else []
    inputs += [x["z"]] if use_z else []
    ref_grads = torch.autograd.grad(ref, inputs, grad_out)
    (got * grad_out).sum().backward()  # through the (reentrant) checkpointed blocks
    got_grads = [t.grad for t in inputs]
    for ref_grad, got_grad in zip(ref_grads, got_grads):
        assert torch.isfinite(got_grad).all()
        assert relative_error(ref_grad, got_grad) < TOL[dtype]


@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
@pytest.mark.parametrize("length", [1, 7, 64, 1000])
@pytest.mark.parametrize("use_z,use_d", [(True, True), (False, False)])
def test_chunked_matches_sequential(length, dtype, use_z, use_d):
    compare(length, dtype, use_z, use_d)


# One combination by default (6 s each on 2 cores); the other three with -m slow.
@pytest.mark.parametrize(
    "dtype,use_z,use_d",
    [
        (torch.float32, True, True),
        pytest.param(torch.float64, True, True, marks=pytest.mark.slow),
        pytest.param(torch.float32, False, False, marks=pytest.mark.slow),
        pytest.param(torch.float64, False, False, marks=pytest.mark.slow),
    ],
)
def test_chunked_matches_sequential_length_10000(dtype, use_z, use_d):
    compare(10_000, dtype, use_z, use_d, batch=1, dim=2, state=2)


@pytest.mark.slow
@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
def test_chunked_matches_sequential_length_10000_wide(dtype):
    compare(10_000, dtype, True, True, batch=2, dim=16, state=16, grouped=True)


@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
def test_strong_decay_stays_finite_and_exact(dtype):
    # delta*|A| sums to thousands over a chunk: exp(-S) would overflow without chunk splitting.
    compare(300, dtype, True, True, grouped=True, delta_scale=30.0)


def test_last_state_and_default_chunks_agree():
    x = make_inputs(500, torch.float64)
    args = [x[k].detach() for k in ("u", "delta", "A", "B", "C")]
    ref, ref_state = selective_scan_sequential(*args, return_last_state=True)
    got, got_state = selective_scan_chunked(*args, return_last_state=True)
    assert relative_error(ref, got) < 1e-10
    assert relative_error(ref_state, got_state) < 1e-10


def test_dispatch_uses_plain_pytorch_on_cpu():
    u = torch.zeros(1, 2, 3)
    assert scan_backend(u) == "compiled"  # inference on the CPU
    assert scan_backend(u.requires_grad_()) == "chunked"  # the compiled scan has no backward
    with torch.no_grad():
        assert scan_backend(u) == "compiled"
    u = u.detach()
    assert scan_backend(u, "sequential") == "sequential"
    with pytest.raises(ValueError):
        scan_backend(u, "bogus")
    x = make_inputs(20, torch.float32)
    args = [x[k].detach() for k in ("u", "delta", "A", "B", "C")]
    assert torch.allclose(selective_scan(*args), selective_scan_sequential(*args), atol=1e-5)


@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
@pytest.mark.parametrize("delta_scale", [0.5, 30.0])
def test_inference_path_matches_sequential(dtype, delta_scale):
    # Without grad the chunked scan works in place; it must give the same numbers.
    x = make_inputs(1000, dtype, grouped=True, delta_scale=delta_scale)
    args = [x[k].detach() for k in ("u", "delta", "A", "B", "C")]
    extra = dict(
        D=x["D"].detach(),
        z=x["z"].detach(),
        delta_bias=x["delta_bias"].detach(),
        delta_softplus=True,
    )
    with torch.no_grad():
        ref = selective_scan_sequential(*args, **extra)
        got = selective_scan_chunked(*args, **extra, chunk=32, block=256)
    assert torch.isfinite(got).all()
    assert relative_error(ref, got) < TOL[dtype]


@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
@pytest.mark.parametrize("grouped", [False, True])
@pytest.mark.parametrize("delta_scale", [0.5, 30.0])
def test_compiled_inference_scan_matches_sequential(dtype, grouped, delta_scale):
    # The compiled loop sums one step at a time as the reference does; only exp and the
    # float accumulation round differently. Lengths over one block check the carried state.
    from mambamos.ops.selective_scan.compiled import selective_scan_compiled

    x = make_inputs(700, dtype, grouped=grouped, delta_scale=delta_scale)
    args = [x[k].detach() for k in ("u", "delta", "A", "B", "C")]
    extra = {
        "D": x["D"].detach(),
        "z": x["z"].detach(),
        "delta_bias": x["delta_bias"].detach(),
        "delta_softplus": True,
    }
    ref = selective_scan_sequential(*args, **extra)
    with torch.inference_mode():
        got = selective_scan_compiled(*args, **extra, block=256)
        auto = selective_scan(*args, **extra)
    assert got.dtype == dtype
    tol = 1e-10 if dtype == torch.float64 else 1e-5
    assert relative_error(ref, got) < tol
    assert relative_error(ref, auto) < tol
    args[1] = args[1].abs()  # no softplus: delta >= 0 keeps the state finite
    bare = selective_scan_compiled(*args)  # no D, z, bias or softplus
    assert relative_error(selective_scan_sequential(*args), bare) < tol


def test_compiled_backend_refuses_gradients():
    x = make_inputs(10, torch.float32)
    args = [x[k] for k in ("u", "delta", "A", "B", "C")]
    with pytest.raises(RuntimeError, match="no backward"):
        selective_scan(*args, backend="compiled")
