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

from sizer.apps.parse import ParsedMesh, parse_mesh
from sizer.body import BodyModel, default_body
from sizer.garments import template
from sizer.models import ParserNet, SizerNet
from sizer.sizes import SIZES, size_index

__all__ = [
    "ResizedMesh",
    "check_betas",
    "check_size",
    "resize_garment",
    "resize_mesh",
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


def sizer_net_for(garment_class: str, body: BodyModel, net: SizerNet | None) -> SizerNet:
    """`net` checked against the class, or the shipped SizerNet."""
    from sizer.models.pretrained import load_pretrained

    if net is not None:
        if net.garment_class != garment_class:
            raise ValueError(
                f"the SizerNet given is for {net.garment_class!r}, not {garment_class!r}"
            )
        return net
    loaded = load_pretrained("sizer", garment_class, body)
    assert isinstance(loaded, SizerNet)
    return loaded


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
) -> dict[str, NDArray[np.float64]]:
    """`garment` (m, 3), of class `garment_class` in `size_in` on the body
    `betas` (S,), `pose` (J, 3) (default: the A-pose) and `trans` (3,)
    (default: 0), in each size of `sizes_out`: {size: (m, 3)}. `net`
    defaults to the shipped SizerNet."""
    model = body if body is not None else default_body()
    tpl = template(garment_class, model)
    vertices = np.asarray(garment, dtype=np.float32)
    if vertices.shape != (tpl.num_vertices, 3):
        raise ValueError(
            f"garment has {vertices.shape[0] if vertices.ndim == 2 else vertices.shape} "
            f"vertices but the {garment_class} template has {tpl.num_vertices}; resize "
            "garments registered to that template"
        )
    index_in = check_size(size_in, "size_in")
    indices_out = [check_size(size, "size_out") for size in sizes_out]
    shape = check_betas(betas, model)
    joints = np.zeros((model.num_joints, 3)) if pose is None else np.asarray(pose, dtype=np.float64)
    if joints.shape != (model.num_joints, 3):
        raise ValueError(f"pose: expected ({model.num_joints}, 3), got {joints.shape}")
    shift = np.zeros(3) if trans is None else np.asarray(trans, dtype=np.float64)
    if shift.shape != (3,):
        raise ValueError(f"trans: expected (3,), got {shift.shape}")
    network = sizer_net_for(garment_class, model, net)
    count = len(indices_out)
    with torch.no_grad():
        resized = network(
            torch.from_numpy(vertices)[None].expand(count, -1, -1),
            torch.tensor(shape, dtype=torch.float32)[None].expand(count, -1),
            torch.full((count,), index_in),
            torch.tensor(indices_out),
            torch.tensor(joints, dtype=torch.float32)[None].expand(count, -1, -1),
            torch.tensor(shift, dtype=torch.float32)[None].expand(count, -1),
        )
    return {size: resized[i].double().numpy() for i, size in enumerate(sizes_out)}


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
    parsers: Mapping[str, ParserNet] | None = None,
    sizer_nets: Mapping[str, SizerNet] | None = None,
) -> ResizedMesh:
    """Parse a clothed mesh (V, 3), then resize each of its garments
    (worn in `size_in`) to every size of `sizes_out` on the parsed body
    (paper Fig. 7)."""
    model = body if body is not None else default_body()
    for size in (size_in, *sizes_out):
        check_size(size)
    parsed = parse_mesh(registration, garment_classes, model, parsers)
    garments = {
        name: resize_garment(
            garment,
            name,
            size_in,
            sizes_out,
            parsed.betas,
            parsed.pose,
            model,
            (sizer_nets or {}).get(name),
            parsed.trans,
        )
        for name, garment in parsed.garments.items()
    }
    return ResizedMesh(parsed, garments)
