"""Gather-sum against a dense einsum, gradients against autograd and gradcheck."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from sizer.geometry import gather_sum, gather_sum_backward, torch_gather_sum
from sizer.geometry.gather import torch_ops_backward, torch_ops_forward


def problem(
    batch: int, rows: int, k: int, n: int, seed: int = 0, dtype: type = np.float32
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    weights: np.ndarray = rng.normal(size=(batch, rows, k)).astype(dtype)
    indices = rng.integers(0, n, (rows, k)).astype(np.int64)
    sources: np.ndarray = rng.normal(size=(batch, n, 3)).astype(dtype)
    return weights, indices, sources


def dense(weights: np.ndarray, indices: np.ndarray, sources: np.ndarray) -> np.ndarray:
    """The same sum as a dense matrix product: W_dense (B, m, n) @ M."""
    batch, rows, k = weights.shape
    matrix = np.zeros((batch, rows, sources.shape[1]))
    for i in range(rows):
        for j in range(k):
            matrix[:, i, indices[i, j]] += weights[:, i, j]
    product: np.ndarray = np.einsum("bmn,bnc->bmc", matrix, sources.astype(np.float64))
    return product


@pytest.mark.parametrize(
    ("batch", "rows", "k"), [(1, 10, 1), (3, 257, 5), (6, 600, 7), (9, 40, 50)]
)
def test_forward_matches_dense_product(batch: int, rows: int, k: int) -> None:
    weights, indices, sources = problem(batch, rows, k, n=37)
    out = gather_sum(weights, indices, sources)
    assert out.dtype == np.float32
    np.testing.assert_allclose(out, dense(weights, indices, sources), rtol=1e-4, atol=1e-4)


def test_float64_runs_in_float64() -> None:
    weights, indices, sources = problem(2, 50, 4, n=20, dtype=np.float64)
    out = gather_sum(weights, indices, sources)
    assert out.dtype == np.float64
    np.testing.assert_allclose(out, dense(weights, indices, sources), rtol=1e-12)


@pytest.mark.parametrize("batch", [1, 2, 5])
def test_backward_matches_torch_autograd(batch: int) -> None:
    weights, indices, sources = problem(batch, 300, 6, n=40, seed=batch)
    grad_out = np.random.default_rng(9).normal(size=(batch, 300, 3)).astype(np.float32)
    w = torch.tensor(weights, dtype=torch.float64, requires_grad=True)
    s = torch.tensor(sources, dtype=torch.float64, requires_grad=True)
    reference = (w.unsqueeze(-1) * s[:, torch.from_numpy(indices)]).sum(2)
    torch.autograd.backward(reference, torch.from_numpy(grad_out).double())
    assert w.grad is not None
    assert s.grad is not None
    grad_weights, grad_sources = gather_sum_backward(weights, indices, sources, grad_out)
    np.testing.assert_allclose(grad_weights, w.grad.numpy(), rtol=1e-4, atol=1e-4)
    np.testing.assert_allclose(grad_sources, s.grad.numpy(), rtol=1e-4, atol=1e-4)


def test_autograd_function_passes_gradcheck() -> None:
    weights, indices, sources = problem(2, 12, 4, n=9, dtype=np.float64)
    w = torch.tensor(weights, requires_grad=True)
    s = torch.tensor(sources, requires_grad=True)
    assert torch.autograd.gradcheck(
        lambda w, s: torch_gather_sum(w, torch.from_numpy(indices), s), (w, s)
    )


def test_autograd_function_float32_matches_torch_ops() -> None:
    weights, indices, sources = problem(3, 100, 5, n=30)
    w = torch.tensor(weights, requires_grad=True)
    s = torch.tensor(sources, requires_grad=True)
    out = torch_gather_sum(w, torch.from_numpy(indices), s)
    assert out.dtype == torch.float32
    torch.autograd.backward(out.square().sum())
    w2 = torch.tensor(weights, requires_grad=True)
    s2 = torch.tensor(sources, requires_grad=True)
    torch.autograd.backward(
        (w2.unsqueeze(-1) * s2[:, torch.from_numpy(indices)]).sum(2).square().sum()
    )
    assert w.grad is not None
    assert w2.grad is not None
    torch.testing.assert_close(w.grad, w2.grad, rtol=1e-4, atol=1e-4)
    torch.testing.assert_close(s.grad, s2.grad, rtol=1e-4, atol=1e-4)


def test_backward_is_deterministic() -> None:
    weights, indices, sources = problem(2, 2000, 8, n=50)
    grad_out = np.ones((2, 2000, 3), np.float32)
    first = gather_sum_backward(weights, indices, sources, grad_out)
    for _ in range(3):
        again = gather_sum_backward(weights, indices, sources, grad_out)
        np.testing.assert_array_equal(again[1], first[1])


def test_torch_ops_path_used_on_cuda_matches_the_kernels() -> None:
    # The CUDA branch is plain torch ops; run those ops on CPU tensors here
    # (no GPU needed) and compare with the Rust kernels.
    weights, indices, sources = problem(3, 80, 6, n=25, seed=4)
    grad_out = np.random.default_rng(5).normal(size=(3, 80, 3)).astype(np.float32)
    w, s = torch.from_numpy(weights), torch.from_numpy(sources)
    idx, g = torch.from_numpy(indices), torch.from_numpy(grad_out)
    np.testing.assert_allclose(
        torch_ops_forward(w, idx, s).numpy(),
        gather_sum(weights, indices, sources),
        rtol=1e-5,
        atol=1e-5,
    )
    expected = gather_sum_backward(weights, indices, sources, grad_out)
    for got, want in zip(torch_ops_backward(w, idx, s, g), expected, strict=True):
        np.testing.assert_allclose(got.numpy(), want, rtol=1e-4, atol=1e-4)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_cuda_tensors_use_torch_ops() -> None:
    weights, indices, sources = problem(2, 50, 4, n=20, dtype=np.float64)
    w = torch.tensor(weights, device="cuda", requires_grad=True)
    s = torch.tensor(sources, device="cuda", requires_grad=True)
    out = torch_gather_sum(w, torch.from_numpy(indices).cuda(), s)
    np.testing.assert_allclose(
        out.detach().cpu().numpy(), dense(weights, indices, sources), rtol=1e-10
    )
    assert torch.autograd.gradcheck(
        lambda w, s: torch_gather_sum(w, torch.from_numpy(indices).cuda(), s), (w, s)
    )
