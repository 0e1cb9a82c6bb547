"""Gather-sum: `out[b, i] = sum_k weights[b, i, k] * sources[b, indices[i, k]]`.

This is ParserNet's `G = W M` (paper eq. 6) with the sparse `W` stored as K
weights per output vertex. The CPU kernel streams `weights` once; `GatherSum`
wraps it (and its backward) as a torch autograd Function.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from sizer import _arrays, _core

__all__ = ["GatherSum", "gather_sum", "gather_sum_backward", "torch_gather_sum"]


def _float_dtype(weights: NDArray[Any], sources: NDArray[Any]) -> type[np.floating[Any]]:
    both_double = weights.dtype == np.float64 and sources.dtype == np.float64
    return np.float64 if both_double else np.float32


def _check(
    weights: Any, indices: Any, sources: Any
) -> tuple[NDArray[Any], NDArray[np.int32], NDArray[Any]]:
    w = _arrays.to_numpy(weights, "weights")
    s = _arrays.to_numpy(sources, "sources")
    dtype = _float_dtype(w, s)
    w = _arrays.float_array(w, "weights", (None, None, None), dtype=dtype)
    s = _arrays.float_array(s, "sources", (w.shape[0], None, 3), dtype=dtype)
    idx = _arrays.integer_array(indices, "indices", (w.shape[1], w.shape[2]))
    if idx.size and (idx.min() < 0 or idx.max() >= s.shape[1]):
        raise ValueError(
            f"indices: values {idx.min()}..{idx.max()} are not rows of sources "
            f"(0 <= index < {s.shape[1]})"
        )
    return w, idx, s


def gather_sum(weights: Any, indices: Any, sources: Any) -> NDArray[Any]:
    """Weighted sum of gathered rows.

    Args:
        weights: (B, m, K) float.
        indices: (m, K) integers in [0, n), shared by the batch.
        sources: (B, n, 3) float.

    Returns:
        (B, m, 3), float64 when weights and sources are both float64, else
        float32. NaN in the inputs propagates (it is not checked, for speed).
    """
    return _core.gather_sum(*_check(weights, indices, sources))


def gather_sum_backward(
    weights: Any, indices: Any, sources: Any, grad_out: Any
) -> tuple[NDArray[Any], NDArray[Any]]:
    """Gradients of `gather_sum` for an upstream gradient `grad_out` (B, m, 3):
    `(d weights (B, m, K), d sources (B, n, 3))`, the latter by scatter-add."""
    w, idx, s = _check(weights, indices, sources)
    g = _arrays.float_array(grad_out, "grad_out", (w.shape[0], w.shape[1], 3), dtype=w.dtype)
    return _core.gather_sum_backward(w, idx, s, g)


def torch_ops_forward(
    weights: torch.Tensor, indices: torch.Tensor, sources: torch.Tensor
) -> torch.Tensor:
    """Gather-sum in plain torch ops, for devices the Rust kernel cannot read."""
    gathered = sources[:, indices]  # (B, m, K, 3)
    return (weights.unsqueeze(-1) * gathered).sum(dim=2)


def torch_ops_backward(
    weights: torch.Tensor, indices: torch.Tensor, sources: torch.Tensor, grad_out: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """`(d weights, d sources)` of `torch_ops_forward`, scatter-adding into sources."""
    batch, rows, k = weights.shape
    grad_weights = (grad_out.unsqueeze(2) * sources[:, indices]).sum(-1)  # (B, m, K)
    contributions = (weights.unsqueeze(-1) * grad_out.unsqueeze(2)).reshape(batch, rows * k, 3)
    grad_sources = torch.zeros_like(sources).index_add_(1, indices.reshape(-1), contributions)
    return grad_weights, grad_sources


class GatherSum(torch.autograd.Function):
    """Autograd Function for `gather_sum`: the Rust kernels for CPU tensors
    (float32 or float64), plain torch ops on other devices (CUDA).

    Use `GatherSum.apply(weights (B, m, K), indices (m, K), sources (B, n, 3))`.
    `indices` gets no gradient.
    """

    @staticmethod
    def forward(
        ctx: Any, weights: torch.Tensor, indices: torch.Tensor, sources: torch.Tensor
    ) -> torch.Tensor:
        if weights.dtype != sources.dtype:
            raise ValueError(f"weights are {weights.dtype} but sources are {sources.dtype}")
        # Integers would be rounded through float32 by the kernel; half
        # precisions have no numpy form on the CPU.
        supported = (torch.float32, torch.float64) if weights.device.type == "cpu" else None
        if not weights.is_floating_point() or (supported and weights.dtype not in supported):
            raise ValueError(
                f"weights and sources: expected float32 or float64 tensors, got {weights.dtype}"
            )
        if indices.is_floating_point() or indices.is_complex():
            raise ValueError(f"indices: expected an integer tensor, got {indices.dtype}")
        indices = indices.to(device=weights.device, dtype=torch.long)
        ctx.save_for_backward(weights, indices, sources)
        if weights.device.type != "cpu":
            return torch_ops_forward(weights, indices, sources)
        out = gather_sum(weights.detach().numpy(), indices.numpy(), sources.detach().numpy())
        return torch.from_numpy(out).to(weights.dtype)

    @staticmethod
    def backward(
        ctx: Any, grad_out: torch.Tensor
    ) -> tuple[torch.Tensor | None, None, torch.Tensor | None]:
        weights, indices, sources = ctx.saved_tensors
        if weights.device.type != "cpu":
            grad_weights, grad_sources = torch_ops_backward(weights, indices, sources, grad_out)
        else:
            dw, ds = gather_sum_backward(
                weights.detach().numpy(),
                indices.numpy(),
                sources.detach().numpy(),
                grad_out.detach().contiguous().numpy(),
            )
            grad_weights = torch.from_numpy(dw).to(weights.dtype)
            grad_sources = torch.from_numpy(ds).to(sources.dtype)
        return (
            grad_weights if ctx.needs_input_grad[0] else None,
            None,
            grad_sources if ctx.needs_input_grad[2] else None,
        )


def torch_gather_sum(
    weights: torch.Tensor, indices: torch.Tensor, sources: torch.Tensor
) -> torch.Tensor:
    """Differentiable gather-sum on torch tensors (`GatherSum.apply`, typed).

    Args:
        weights: (B, m, K) float32 or float64.
        indices: (m, K) integer tensor, shared by the batch.
        sources: (B, n, 3), same dtype and device as `weights`.

    Returns:
        (B, m, 3), differentiable in `weights` and `sources`.
    """
    out: torch.Tensor = GatherSum.apply(weights, indices, sources)  # type: ignore[no-untyped-call]
    return out
