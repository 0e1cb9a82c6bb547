"""The paper's linear parsing baseline (Table 1): ParserNet linearised, each
garment vertex a fixed sparse linear combination of its neighbourhood's
input vertices, `G_i = Σ_{j ∈ 𝒩_i} w_ij M_j`, the same `w` for every input,
fitted by LASSO.

The m problems (one per garment vertex, K weights shared by x, y and z) are
solved together by coordinate descent on their K x K normal equations,
which are accumulated one training sample at a time, so memory stays at
m K² floats whatever the number of samples.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from sizer.garments import GarmentTemplate

__all__ = ["LASSO_ALPHA", "LassoParser"]

LASSO_ALPHA = 1e-5  # m²: the L1 weight against the mean squared error (see `fit`)


@dataclass
class LassoParser:
    """Attributes:
    template: the garment class's template (its neighbourhoods `𝒩_i`).
    weights: (m, K) float64, row i the combination of `M[neighbourhoods[i]]`.
    """

    template: GarmentTemplate
    weights: NDArray[np.float64]

    @classmethod
    def fit(
        cls,
        template: GarmentTemplate,
        pairs: Iterable[tuple[Any, Any]],
        alpha: float = LASSO_ALPHA,
        iterations: int = 200,
    ) -> LassoParser:
        """Fit to `(registration (V, 3), garment (m, 3))` training pairs,
        minimising per garment vertex `1/(2N) Σ ||Σ_j w_ij M_j - G_i||² +
        alpha ||w_i||_1` over the N = 3 n coordinates of the n samples, with
        `iterations` sweeps of coordinate descent."""
        if alpha < 0 or iterations < 1:
            raise ValueError(f"expected alpha >= 0 and iterations >= 1, got {alpha}, {iterations}")
        neighbours = torch.from_numpy(template.neighbourhoods)
        m, k = neighbours.shape
        gram = torch.zeros(m, k, k, dtype=torch.float64)
        moment = torch.zeros(m, k, dtype=torch.float64)
        rows = 0
        for registration, garment in pairs:
            mesh = torch.as_tensor(np.asarray(registration), dtype=torch.float64)
            target = torch.as_tensor(np.asarray(garment), dtype=torch.float64)
            if mesh.shape != (template.num_body_vertices, 3) or target.shape != (m, 3):
                raise ValueError(
                    f"expected registration ({template.num_body_vertices}, 3) and garment "
                    f"({m}, 3), got {tuple(mesh.shape)} and {tuple(target.shape)}"
                )
            local = mesh[neighbours]  # (m, K, 3)
            gram += torch.einsum("ikc,ilc->ikl", local, local)
            moment += torch.einsum("ikc,ic->ik", local, target)
            rows += 3
        if rows == 0:
            raise ValueError("LassoParser.fit: no training pairs")
        gram /= rows
        moment /= rows
        # Cyclic coordinate descent, all m problems at once: neighbouring
        # vertices are nearly collinear features, where it converges far
        # faster than gradient methods.
        # Laid out coordinate-major so each update touches contiguous memory.
        columns = gram.permute(2, 1, 0).contiguous()  # (K, K, m): columns[j] = gram[:, :, j].T
        diagonal = torch.diagonal(gram, dim1=1, dim2=2).T.clamp_min(1e-18).contiguous()  # (K, m)
        targets = moment.T.contiguous()  # (K, m)
        weights = torch.zeros(k, m, dtype=torch.float64)
        product = torch.zeros(k, m, dtype=torch.float64)  # (gram @ weights), transposed
        for _ in range(iterations):
            for j in range(k):
                residual = targets[j] - product[j] + diagonal[j] * weights[j]
                updated = residual.sign() * (residual.abs() - alpha).clamp_min(0.0) / diagonal[j]
                product += columns[j] * (updated - weights[j])
                weights[j] = updated
        weights = weights.T.contiguous()
        return cls(template, weights.numpy())

    def predict(self, registration: Any) -> NDArray[np.float64]:
        """The garment (m, 3), or (B, m, 3) for registrations (B, V, 3)."""
        mesh = np.asarray(registration, dtype=np.float64)
        if mesh.shape[-2:] != (self.template.num_body_vertices, 3):
            raise ValueError(
                f"registration: expected (..., {self.template.num_body_vertices}, 3), "
                f"got {mesh.shape}"
            )
        local = mesh[..., self.template.neighbourhoods, :]  # (..., m, K, 3)
        garment: NDArray[np.float64] = np.einsum("ik,...ikc->...ic", self.weights, local)
        return garment
