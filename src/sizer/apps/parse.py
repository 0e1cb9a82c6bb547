"""Parsing a clothed mesh (paper Sec. 4.2, Fig. 5): the pose and shape
regressors give the smooth body, ParserNet gives each garment layer and
the body under the clothing."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from numpy.typing import NDArray

from sizer import _arrays
from sizer.apps.session import Session
from sizer.body import BodyModel
from sizer.garments import template, visible_skin
from sizer.models import (
    NeighbourhoodParser,
    ParserInput,
    PoseRegressor,
    ShapeRegressor,
    regressed_smooth_body,
)
from sizer.models.body_parser import BODY
from sizer.registration.person import registration_problem

if TYPE_CHECKING:
    import trimesh

    from sizer.io import Mesh

__all__ = ["ParsedMesh", "check_registration", "parse_mesh"]


@dataclass
class ParsedMesh:
    """Attributes:
    betas: (S,) the regressed shape β̂.
    pose: (J, 3) the regressed pose θ̂ (axis-angle).
    trans: (3,) where the body is: the mean offset of the uncovered
        skin (vertices no worn garment covers) from `M(β̂, θ̂, 0)` at the
        origin (the regressors see centred meshes).
    smooth_body: (V, 3) the smooth body `M(β̂, θ̂, 0)` moved by `trans`.
    body: (V, 3) the body under the clothing, `f^B`.
    garments: class -> (m, 3) each parsed garment layer, `f^g`.
    body_faces: (F, 3) int32 the body model's triangles (of `body` and
        `smooth_body`); garment_faces: class -> its template's triangles.
    """

    betas: NDArray[np.float64]
    pose: NDArray[np.float64]
    trans: NDArray[np.float64]
    smooth_body: NDArray[np.float64]
    body: NDArray[np.float64]
    garments: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    body_faces: NDArray[np.int32] = field(default_factory=lambda: np.zeros((0, 3), np.int32))
    garment_faces: dict[str, NDArray[np.int32]] = field(default_factory=dict)

    def meshes(self) -> dict[str, Mesh]:
        """Every layer as a `sizer.io.Mesh`: "body", "smooth_body" and each
        garment class."""
        from sizer.io import Mesh

        layers = {
            "body": Mesh(self.body.astype(np.float32), self.body_faces),
            "smooth_body": Mesh(self.smooth_body.astype(np.float32), self.body_faces),
        }
        for name, garment in self.garments.items():
            layers[name] = Mesh(garment.astype(np.float32), self.garment_faces[name])
        return layers

    def to_trimesh(self) -> trimesh.Scene:
        """The body under the clothing and the garments as one
        `trimesh.Scene`, its geometry named "body" and by garment class
        (each a Trimesh in its template's vertex order)."""
        try:
            import trimesh
        except ImportError as error:
            raise ImportError("to_trimesh needs trimesh: pip install 'sizer[trimesh]'") from error
        scene = trimesh.Scene()
        for name, mesh in self.meshes().items():
            if name != "smooth_body":
                scene.add_geometry(mesh.to_trimesh(), node_name=name, geom_name=name)
        return scene


def check_registration(vertices: Any, body: BodyModel, name: str = "mesh") -> NDArray[np.float32]:
    """`vertices` (or a mesh object's) as (V, 3) float32, or a ValueError
    saying that the mesh must be registered to `body` (same vertex count
    and order, in the body frame: `registration_problem`)."""
    array = np.asarray(_arrays.vertices_of(vertices), dtype=np.float32)
    if array.ndim != 2 or array.shape[1] != 3:
        raise ValueError(f"{name}: expected (V, 3) vertices, got shape {array.shape}")
    if len(array) != body.num_vertices:
        model_name = body.data.name.split(" (")[0]
        raise ValueError(
            f"{name} has {len(array)} vertices but the body model {model_name!r} has "
            f"{body.num_vertices}; parse meshes registered to that body model"
        )
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name}: vertices contain NaN or infinity")
    problem = registration_problem(array, body)
    if problem is not None:
        raise ValueError(
            f"{name} has the body's vertex count but is {problem}; give a registration in "
            "the body frame (metres, Z up, facing -Y), or register it first as a raw scan "
            "(sizer.registration.register, `sizer register`)"
        )
    return array


def parse_mesh(
    registration: Any,
    garment_classes: Sequence[str],
    body: BodyModel | None = None,
    parsers: Mapping[str, NeighbourhoodParser] | None = None,
    pose_regressor: PoseRegressor | None = None,
    shape_regressor: ShapeRegressor | None = None,
    session: Session | None = None,
) -> ParsedMesh:
    """Parse `registration` (V, 3), a clothed mesh registered to `body`
    (default: the embedded body model), into the garments of
    `garment_classes` (at most one upper and one lower) and the body. Any
    mesh object in the body's vertex order serves (a `trimesh.Trimesh`, a
    sizer `Mesh`, a `Registration`).

    Networks not given are the session's (the shipped ones); `parsers`
    maps a class to its ParserNet (and "body" to the BodyParserNet).
    """
    session = session if session is not None else Session(body)
    model = session.body
    vertices = check_registration(registration, model)
    layers = [template(name, model).layer for name in garment_classes]
    if len(layers) != len(set(layers)):
        raise ValueError(
            f"garment classes {list(garment_classes)}: at most one upper and one lower garment"
        )
    nets = dict(parsers or {})
    for name in [*garment_classes, BODY]:
        if name not in nets:
            nets[name] = session.parser(name)
    pose_net = pose_regressor or session.pose_regressor()
    shape_net = shape_regressor or session.shape_regressor()
    mesh = torch.from_numpy(vertices)[None]  # (1, V, 3)
    with torch.no_grad():
        skin = torch.from_numpy(visible_skin(garment_classes, model))[None]  # (1, V)
        fit = regressed_smooth_body(model, pose_net, shape_net, mesh, skin)
        betas, pose, trans, smooth = fit.betas, fit.pose, fit.trans[0], fit.vertices
        inputs = ParserInput(mesh, betas, pose, None, smooth_body=smooth, skin=skin)
        under = nets[BODY].parse(inputs)
        garments = {name: nets[name].parse(inputs)[0].double().numpy() for name in garment_classes}
    return ParsedMesh(
        betas=betas[0].double().numpy(),
        pose=pose[0].double().numpy(),
        trans=trans.double().numpy(),
        smooth_body=smooth[0].double().numpy(),
        body=under[0].double().numpy(),
        garments=garments,
        body_faces=model.faces.numpy().astype(np.int32),
        garment_faces={
            name: template(name, model).faces.astype(np.int32) for name in garment_classes
        },
    )
