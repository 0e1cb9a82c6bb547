"""What the applications share between and within calls, so each piece of
work is done once: the body model, the shipped networks (each loaded on
first use), and the posed bodies they dress, each skinned once with its
garment frames and the BVH of its smooth surface built on first use.

    session = Session()
    fitted = session.posed_body(betas)           # skinned once
    fitted.frame(template("t-shirt", body))      # from that skinning
    fitted.bvh.signed_distances(garment)         # BVH built once
    fitted.under(parsed.body).bvh                # another surface on that skeleton

`parse_mesh`, `resize_garment`, `resize_mesh`, `recommend` and the demo
take a `session`; without one they make their own for the call.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn

from sizer import _arrays
from sizer.body import BodyModel, default_body, measure
from sizer.body.lbs import SkinnedBody
from sizer.body.measurements import BodyMeasurements
from sizer.garments import GarmentFrame, GarmentTemplate, frame_of_skinned
from sizer.geometry import MeshBVH
from sizer.models import NeighbourhoodParser, PoseRegressor, ShapeRegressor, SizerNet
from sizer.models.pretrained import load_pretrained

__all__ = ["BodySurface", "PosedBody", "Session"]


@dataclass(eq=False)
class BodySurface:
    """A body surface in the body model's topology that garments are
    measured against, with its BVH and tape measurements built on first use.

    Attributes:
        body: the body model; vertices: (V, 3) the surface; joints: (J, 3)
            the skeleton it stands on (for the measurements' landmarks).
    """

    body: BodyModel
    vertices: NDArray[np.float32]
    joints: NDArray[np.float64]

    @functools.cached_property
    def bvh(self) -> MeshBVH:
        """The BVH of the surface, built on first use."""
        return MeshBVH(self.vertices, self.body.faces.cpu().numpy())

    @functools.cached_property
    def measurements(self) -> BodyMeasurements:
        """The surface's tape measurements (`sizer.body.measure`)."""
        body = self.body
        return measure(
            self.vertices,
            body.faces.cpu().numpy(),
            self.joints,
            body.joint_names,
            body.region_labels.cpu().numpy(),
        )


@dataclass(eq=False)
class PosedBody:
    """One body the applications work on, skinned once.

    Attributes:
        body: the body model.
        betas: (1, S), pose: (1, J, 3), trans: (1, 3) its parameters.
        skinned: the skinning of `M(β, θ, 0)` moved by `trans`.
    """

    body: BodyModel
    betas: torch.Tensor
    pose: torch.Tensor
    trans: torch.Tensor
    skinned: SkinnedBody
    _frames: dict[str, GarmentFrame] = field(default_factory=dict, repr=False)

    @functools.cached_property
    def vertices(self) -> NDArray[np.float32]:
        """(V, 3) the smooth body's surface."""
        vertices: NDArray[np.float32] = self.skinned.vertices[0].detach().cpu().float().numpy()
        return vertices

    @functools.cached_property
    def surface(self) -> BodySurface:
        """The smooth body's surface, to measure garments against."""
        return self.under(self.vertices)

    @property
    def bvh(self) -> MeshBVH:
        """The BVH of the smooth body's surface, built on first use."""
        return self.surface.bvh

    def under(self, vertices: Any) -> BodySurface:
        """Another surface (V, 3) on this body's skeleton: e.g. the body
        under the clothing that a parse found (`ParsedMesh.body`)."""
        surface = np.asarray(_arrays.vertices_of(vertices), dtype=np.float32)
        if surface.shape != (self.body.num_vertices, 3):
            raise ValueError(
                f"under: expected ({self.body.num_vertices}, 3) vertices of the body model, "
                f"got {surface.shape}"
            )
        joints = self.skinned.joints[0].detach().cpu().double().numpy()
        return BodySurface(self.body, surface, joints)

    def frame(self, template: GarmentTemplate) -> GarmentFrame:
        """`template`'s frame on this body (batch 1), from its skinning."""
        if template.name not in self._frames:
            self._frames[template.name] = frame_of_skinned(
                self.body, template, self.skinned, self.trans
            )
        return self._frames[template.name]


class Session:
    """The body model and the shipped networks of the applications.

    Args:
        body: the body model (default: the embedded one).
        networks: networks to use instead of the shipped ones, by
            ("parser" | "sizer", class) or ("pose" | "shape", None).
    """

    def __init__(
        self,
        body: BodyModel | None = None,
        networks: dict[tuple[str, str | None], nn.Module] | None = None,
    ) -> None:
        self.body = body if body is not None else default_body()
        self._networks: dict[tuple[str, str | None], nn.Module] = dict(networks or {})

    def _network(self, kind: str, garment_class: str | None) -> nn.Module:
        key = (kind, garment_class)
        if key not in self._networks:
            self._networks[key] = load_pretrained(kind, garment_class, self.body)
        return self._networks[key]

    def use(self, kind: str, garment_class: str | None, network: nn.Module) -> None:
        """Use `network` for (`kind`, `garment_class`) from now on."""
        self._networks[(kind, garment_class)] = network

    def parser(self, garment_class: str) -> NeighbourhoodParser:
        """The ParserNet of a garment class, or the BodyParserNet ("body")."""
        network = self._network("parser", garment_class)
        if not isinstance(network, NeighbourhoodParser):
            raise ValueError(f"the parser of {garment_class!r} is no ParserNet")
        return network

    def sizer_net(self, garment_class: str) -> SizerNet:
        network = self._network("sizer", garment_class)
        if not isinstance(network, SizerNet):
            raise ValueError(f"the sizer network of {garment_class!r} is not a SizerNet")
        return network

    def pose_regressor(self) -> PoseRegressor:
        network = self._network("pose", None)
        assert isinstance(network, PoseRegressor)
        return network

    def shape_regressor(self) -> ShapeRegressor:
        network = self._network("shape", None)
        assert isinstance(network, ShapeRegressor)
        return network

    def posed_body(
        self, betas: Any, pose: Any | None = None, trans: Any | None = None
    ) -> PosedBody:
        """The body `betas` (S,) in `pose` (J, 3; default: the A-pose) at
        `trans` (3,; default: 0), skinned now, once."""
        dtype = self.body.template.dtype
        shape = torch.as_tensor(np.asarray(betas, dtype=np.float64), dtype=dtype).reshape(1, -1)
        joints = torch.zeros(1, self.body.num_joints, 3, dtype=dtype)
        if pose is not None:
            joints = torch.as_tensor(np.asarray(pose, dtype=np.float64), dtype=dtype)[None]
        shift = torch.zeros(1, 3, dtype=dtype)
        if trans is not None:
            shift = torch.as_tensor(np.asarray(trans, dtype=np.float64), dtype=dtype)[None]
        with torch.no_grad():
            skinned = self.body.skin(shape, joints, shift)
        return PosedBody(self.body, shape, joints, shift, skinned)
