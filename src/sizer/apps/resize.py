"""Resizing (paper Sec. 4.3, Fig. 6-7): a garment on a body from one size
to another with SizerNet, and the tandem of parsing a clothed mesh and
resizing every garment in it."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from sizer import _arrays
from sizer.apps.parse import ParsedMesh, parse_mesh
from sizer.apps.session import PosedBody, Session
from sizer.body import BodyModel
from sizer.garments import template
from sizer.models import NeighbourhoodParser, SizerNet
from sizer.sizes import SIZES, size_index

__all__ = [
    "ResizedMesh",
    "check_betas",
    "check_pose",
    "check_size",
    "resize_garment",
    "resize_mesh",
    "resize_on",
    "sizer_net_for",
]


def check_size(label: str, name: str = "size") -> int:
    """The index of a size label in ("S", "M", "L", "XL"), or a ValueError:
    the applications take labels only, never indices."""
    if not isinstance(label, str):
        raise ValueError(f"{name}: expected a size label {list(SIZES)}, got {label!r}")
    return size_index(label, name)


# β are in standard deviations of the body model's shape space: the data
# are drawn within about ±3 and the networks know nothing beyond; past 10
# the surface is no longer a human body (1e30 gave vertices at 1e27 m).
BETA_LIMIT = 10.0


def check_betas(betas: Any, body: BodyModel) -> NDArray[np.float64]:
    """Shape coefficients as (S,) float64: a list of at most the body
    model's count of finite numbers within ±BETA_LIMIT, padded with zeros."""
    try:
        array = np.asarray(betas, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"betas: expected a list of numbers, got {betas!r}") from None
    if array.ndim != 1 or len(array) > body.num_betas:
        raise ValueError(
            f"betas: expected a list of at most {body.num_betas} numbers for body model "
            f"{body.data.name!r}, got shape {array.shape}"
        )
    if not np.all(np.abs(array) <= BETA_LIMIT):  # NaN fails too
        raise ValueError(
            f"betas: expected finite values within ±{BETA_LIMIT:g} (standard deviations "
            f"of the shape space), got {array.tolist()}"
        )
    return np.concatenate([array, np.zeros(body.num_betas - len(array))])


def sizer_net_for(garment_class: str, session: Session, net: SizerNet | None) -> SizerNet:
    """`net` checked against the class, or the session's SizerNet."""
    if net is not None:
        if net.garment_class != garment_class:
            raise ValueError(
                f"the SizerNet given is for {net.garment_class!r}, not {garment_class!r}"
            )
        return net
    return session.sizer_net(garment_class)


def check_pose(pose: Any | None, trans: Any | None, body: BodyModel) -> tuple[Any, Any]:
    """`pose` as (J, 3) and `trans` as (3,) float64 arrays (None stays None)."""
    joints = None if pose is None else np.asarray(pose, dtype=np.float64)
    if joints is not None and joints.shape != (body.num_joints, 3):
        raise ValueError(f"pose: expected ({body.num_joints}, 3), got {joints.shape}")
    shift = None if trans is None else np.asarray(trans, dtype=np.float64)
    if shift is not None and shift.shape != (3,):
        raise ValueError(f"trans: expected (3,), got {shift.shape}")
    return joints, shift


def resize_on(
    posed: PosedBody,
    network: SizerNet,
    garment: NDArray[np.float32],
    index_in: int,
    indices_out: Sequence[int],
) -> NDArray[np.float64]:
    """SizerNet on a body skinned once: `garment` (m, 3) in size `index_in`
    -> (len(indices_out), m, 3), every size in one batch."""
    count = len(indices_out)
    frame = posed.frame(network.template)
    with torch.no_grad():
        resized = network(
            torch.from_numpy(garment)[None].expand(count, -1, -1),
            posed.betas.float().expand(count, -1),
            torch.full((count,), index_in),
            torch.tensor(list(indices_out)),
            frame=frame,
        )
    result: NDArray[np.float64] = resized.double().numpy()
    return result


def resize_garment(
    garment: Any,
    garment_class: str,
    size_in: str,
    sizes_out: Sequence[str],
    betas: Any,
    pose: Any | None = None,
    body: BodyModel | None = None,
    net: SizerNet | None = None,
    trans: Any | None = None,
    session: Session | None = None,
) -> dict[str, NDArray[np.float64]]:
    """`garment` (m, 3) (or a mesh object in its template's order), of
    class `garment_class` in `size_in` on the body `betas` (S,), `pose`
    (J, 3) (default: the A-pose) and `trans` (3,) (default: 0), in each size
    of `sizes_out`: {size: (m, 3)}. `net` defaults to the session's
    (shipped) SizerNet."""
    session = session if session is not None else Session(body)
    model = session.body
    tpl = template(garment_class, model)
    vertices = np.asarray(_arrays.vertices_of(garment), dtype=np.float32)
    if vertices.shape != (tpl.num_vertices, 3):
        raise ValueError(
            f"garment has {vertices.shape[0] if vertices.ndim == 2 else vertices.shape} "
            f"vertices but the {garment_class} template has {tpl.num_vertices}; resize "
            "garments registered to that template"
        )
    index_in = check_size(size_in, "size_in")
    indices_out = [check_size(size, "size_out") for size in sizes_out]
    shape = check_betas(betas, model)
    joints, shift = check_pose(pose, trans, model)
    network = sizer_net_for(garment_class, session, net)
    posed = session.posed_body(shape, joints, shift)
    resized = resize_on(posed, network, vertices, index_in, indices_out)
    return {size: resized[i] for i, size in enumerate(sizes_out)}


@dataclass
class ResizedMesh:
    """Attributes:
    parsed: the parse of the input mesh.
    garments: class -> {size: (m, 3)} every garment in every asked size.
    """

    parsed: ParsedMesh
    garments: dict[str, dict[str, NDArray[np.float64]]]


def resize_mesh(
    registration: Any,
    garment_classes: Sequence[str],
    sizes_out: Sequence[str],
    size_in: str = "M",
    body: BodyModel | None = None,
    parsers: Mapping[str, NeighbourhoodParser] | None = None,
    sizer_nets: Mapping[str, SizerNet] | None = None,
    session: Session | None = None,
) -> ResizedMesh:
    """Parse a clothed mesh (V, 3), then resize each of its garments
    (worn in `size_in`) to every size of `sizes_out` on the parsed body
    (paper Fig. 7)."""
    session = session if session is not None else Session(body)
    for size in (size_in, *sizes_out):
        check_size(size)
    parsed = parse_mesh(registration, garment_classes, parsers=parsers, session=session)
    # Every garment is worn by the one parsed body: skinned once for all.
    posed = session.posed_body(parsed.betas, parsed.pose, parsed.trans)
    indices_out = [size_index(size) for size in sizes_out]
    garments = {}
    for name, garment in parsed.garments.items():
        network = sizer_net_for(name, session, (sizer_nets or {}).get(name))
        resized = resize_on(
            posed, network, garment.astype(np.float32), size_index(size_in), indices_out
        )
        garments[name] = {size: resized[i] for i, size in enumerate(sizes_out)}
    return ResizedMesh(parsed, garments)
