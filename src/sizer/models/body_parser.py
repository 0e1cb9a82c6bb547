"""The body network `f^B` (paper Sec. 4.3): the body under the clothing,
a `NeighbourhoodParser` whose neighbourhoods get one more slot, the smooth
body vertex from the pose/shape regressors, and whose cut-out depends on
the input: the input vertex itself on the visible skin (the paper's
`I^s M`), the smooth body slot under the clothing (see
`sizer.models.parser` for why it also reads `skin`)."""

from __future__ import annotations

from typing import Literal

import numpy as np
import torch

from sizer.body import BodyModel
from sizer.garments.template import NEIGHBOURHOOD
from sizer.geometry import geodesic_knn
from sizer.geometry.differentiable import torch_vertex_normals
from sizer.models.parser import (
    GLOBAL_POINTS,
    SOFT_FLOOR,
    NeighbourhoodParser,
    ParserInput,
    ParserOutput,
)

__all__ = ["BodyParserNet"]

BODY = "body"  # the class name the body network is shipped and trained under


class BodyParserNet(NeighbourhoodParser):
    """`f^B`: the body under the clothing of a registration, given the
    smooth body and which vertices are bare skin.

    Args: as for `ParserNet`, without a template.
    """

    def __init__(
        self,
        body: BodyModel,
        arch: Literal["local", "dense"] = "local",
        k: int = NEIGHBOURHOOD,
        hidden: int = 128,
        code: int = 64,
        readout_rank: int = 2,
        global_points: int = GLOBAL_POINTS,
    ) -> None:
        rest = body.template.detach().cpu().double().numpy()
        faces = body.faces.detach().cpu().numpy()
        count = body.num_vertices
        neighbours = geodesic_knn(rest, faces, np.arange(count), k).indices
        # The extra slot indexes the smooth body, stacked after M.
        smooth_slot = count + np.arange(count)[:, None]
        neighbours = np.concatenate([neighbours, smooth_slot], axis=1)
        prior = np.zeros(neighbours.shape)
        prior[:, -1] = 1.0
        # The cut-out of a visible skin vertex is the input vertex itself.
        skin_prior = (neighbours == np.arange(count)[:, None]).astype(np.float64)
        if not np.all(skin_prior.sum(axis=1) == 1.0):
            raise ValueError("body neighbourhoods must hold each vertex once")
        # One more input per vertex: is it visible skin.
        super().__init__(
            body,
            BODY,
            neighbours,
            prior,
            rest,
            1,
            arch,
            k,
            hidden,
            code,
            readout_rank,
            global_points,
        )
        self.register_buffer("skin_prior", torch.tensor(skin_prior, dtype=torch.float32))

    skin_prior: torch.Tensor

    def forward(
        self,
        registration: torch.Tensor,
        normals: torch.Tensor | None = None,
        smooth_body: torch.Tensor | None = None,
        skin: torch.Tensor | None = None,
    ) -> ParserOutput:
        """Parse the body under `registration` (B, V, 3).

        Args:
            registration: the clothed single-mesh registration.
            normals: (B, V, 3) its vertex normals (computed when None).
            smooth_body: (B, V, 3) the smooth body `M(β̂, θ̂, 0)`.
            skin: (B, V) bool, the vertices no worn garment covers (the
                complement of the worn templates' `covered_body_vertices`).
        """
        normals = self._normals(registration, normals)
        if smooth_body is None or smooth_body.shape != registration.shape:
            raise ValueError(
                "the body network needs smooth_body (B, V, 3) like the registration, got "
                f"{None if smooth_body is None else tuple(smooth_body.shape)}"
            )
        if skin is None or skin.shape != registration.shape[:2]:
            raise ValueError(
                f"the body network needs skin (B, V) = {tuple(registration.shape[:2])}, the "
                f"vertices no garment covers, got {None if skin is None else tuple(skin.shape)}"
            )
        sources = torch.cat([registration, smooth_body], dim=1)  # (B, 2V, 3)
        source_normals = torch.cat([normals, torch_vertex_normals(smooth_body, self.faces)], dim=1)
        visible = skin.to(registration.dtype)[..., None]  # (B, V, 1)
        prior = visible * self.skin_prior + (1.0 - visible) * self.prior  # (B, m, K)
        log_prior = torch.log(prior + SOFT_FLOOR)
        return self._parse(
            registration, normals, sources, source_normals, prior, log_prior, [visible]
        )

    def parse(self, inputs: ParserInput) -> torch.Tensor:
        """The body (B, V, 3) under `inputs.registration`; needs
        `smooth_body` and `skin`."""
        out: ParserOutput = self(
            inputs.registration, smooth_body=inputs.smooth_body, skin=inputs.skin
        )
        return out.vertices
