"""Readers for the files of the released SIZER dataset (Tiwari et al. 2020).

The release is password-gated; these readers follow its published layout:

- registrations `singlemesh_{neutral,male,female}.npz`: `betas`, `pose`,
  `trans`, `gar_class`, `sub_scan`, `vh` (SMPL+D vertices, on the
  high-resolution SMPL of 27,554 vertices);
- ParserNet training arrays: `reg` (registrations), one array per garment
  layer (`UpperClothes`, `Pants`, ...), `vn`, `vc`, `name`, `betas`,
  `pose`, `trans`;
- SizerNet size pairs: `{trans,betas,pose,size,scan_name}{0,1,2}`, sizes
  as integers 0..3 (S, M, L, XL);
- scans at `scans/dataset/{subject}/{scan}/model_0.8.obj` with a UV
  segmentation image beside them.

Each reader checks the vertex count against a body model when given one
and says what it found when they differ.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sizer.body import BodyModel
from sizer.io import Mesh, load_mesh

__all__ = [
    "ParserArrays",
    "SizerPairs",
    "SizerRegistrations",
    "load_parser_arrays",
    "load_registrations",
    "load_scan",
    "load_size_pairs",
]

_PARSER_KEYS = {"reg", "vn", "vc", "name", "betas", "pose", "trans"}


def _open(path: str | os.PathLike[str], allow_pickle: bool) -> dict[str, NDArray[Any]]:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no such SIZER file: {path}")
    try:
        with np.load(path, allow_pickle=allow_pickle) as archive:
            return {key: archive[key] for key in archive.files}
    except ValueError as error:
        if "pickle" in str(error).lower():
            raise ValueError(
                f"{path}: holds pickled objects; pass allow_pickle=True if you trust the file"
            ) from None
        raise ValueError(f"{path}: unreadable ({error})") from None
    except (OSError, EOFError) as error:
        raise ValueError(f"{path}: unreadable ({error})") from None


def _require(content: dict[str, NDArray[Any]], keys: tuple[str, ...], path: Any) -> None:
    missing = [key for key in keys if key not in content]
    if missing:
        raise ValueError(f"{path}: missing {', '.join(missing)} (found {sorted(content)})")


def _check_vertices(vertices: NDArray[Any], body: BodyModel | None, path: Any, key: str) -> None:
    if vertices.ndim != 3 or vertices.shape[-1] != 3:
        raise ValueError(f"{path}: {key} should be (N, V, 3), got {vertices.shape}")
    if body is not None and vertices.shape[1] != body.num_vertices:
        raise ValueError(
            f"{path}: {key} has {vertices.shape[1]} vertices per mesh but the body model has "
            f"{body.num_vertices} (the SIZER release uses high-resolution SMPL, 27,554 vertices)"
        )


def _pose(pose: NDArray[Any]) -> NDArray[np.float64]:
    pose = np.asarray(pose, dtype=np.float64)
    return pose.reshape(len(pose), -1, 3) if pose.ndim == 2 else pose


@dataclass(frozen=True)
class SizerRegistrations:
    """Attributes (N registrations):
    vertices: (N, V, 3) SMPL+D vertices.
    betas: (N, S); pose: (N, J, 3) axis-angle; trans: (N, 3).
    garment_classes: (N,) class of the garment worn.
    scans: (N,) subject/scan identifiers.
    """

    vertices: NDArray[np.float32]
    betas: NDArray[np.float64]
    pose: NDArray[np.float64]
    trans: NDArray[np.float64]
    garment_classes: NDArray[np.str_]
    scans: NDArray[np.str_]


def load_registrations(
    path: str | os.PathLike[str], body: BodyModel | None = None, allow_pickle: bool = False
) -> SizerRegistrations:
    """Read a `singlemesh_*.npz` registration file."""
    content = _open(path, allow_pickle)
    _require(content, ("betas", "pose", "trans", "gar_class", "sub_scan", "vh"), path)
    vertices = np.asarray(content["vh"], dtype=np.float32)
    _check_vertices(vertices, body, path, "vh")
    return SizerRegistrations(
        vertices=vertices,
        betas=np.asarray(content["betas"], dtype=np.float64),
        pose=_pose(content["pose"]),
        trans=np.asarray(content["trans"], dtype=np.float64),
        garment_classes=np.asarray(content["gar_class"]).astype(str),
        scans=np.asarray(content["sub_scan"]).astype(str),
    )


@dataclass(frozen=True)
class ParserArrays:
    """Attributes (N samples):
    registrations: (N, V, 3) single-mesh registrations (`reg`).
    garments: layer name (e.g. "UpperClothes", "Pants") → (N, m, 3).
    normals: (N, V, 3) or None (`vn`); colors: (N, V, 3) or None (`vc`).
    names: (N,) sample names; betas, pose, trans as in the registrations.
    """

    registrations: NDArray[np.float32]
    garments: dict[str, NDArray[np.float32]]
    normals: NDArray[np.float32] | None
    colors: NDArray[np.float32] | None
    names: NDArray[np.str_]
    betas: NDArray[np.float64]
    pose: NDArray[np.float64]
    trans: NDArray[np.float64]


def load_parser_arrays(
    path: str | os.PathLike[str], body: BodyModel | None = None, allow_pickle: bool = False
) -> ParserArrays:
    """Read a ParserNet training file: `reg`, one array per garment layer,
    and `vn`, `vc`, `name`, `betas`, `pose`, `trans`."""
    content = _open(path, allow_pickle)
    _require(content, ("reg", "name", "betas", "pose", "trans"), path)
    registrations = np.asarray(content["reg"], dtype=np.float32)
    _check_vertices(registrations, body, path, "reg")
    garments = {
        key: np.asarray(value, dtype=np.float32)
        for key, value in content.items()
        if key not in _PARSER_KEYS
    }
    if not garments:
        raise ValueError(f"{path}: no garment arrays besides {sorted(_PARSER_KEYS)}")
    for key, value in garments.items():
        if value.ndim != 3 or len(value) != len(registrations):
            raise ValueError(
                f"{path}: garment {key} should be (N={len(registrations)}, m, 3), got {value.shape}"
            )
    optional = {
        key: np.asarray(content[key], dtype=np.float32) if key in content else None
        for key in ("vn", "vc")
    }
    return ParserArrays(
        registrations=registrations,
        garments=garments,
        normals=optional["vn"],
        colors=optional["vc"],
        names=np.asarray(content["name"]).astype(str),
        betas=np.asarray(content["betas"], dtype=np.float64),
        pose=_pose(content["pose"]),
        trans=np.asarray(content["trans"], dtype=np.float64),
    )


@dataclass(frozen=True)
class SizerPairs:
    """Triples of one subject in up to three sizes (k = 0, 1, 2).

    Attributes:
        sizes: (N, 3) integers 0..3 (S, M, L, XL).
        betas: (N, 3, S); pose: (N, 3, J, 3); trans: (N, 3, 3).
        scan_names: (N, 3).
    """

    sizes: NDArray[np.int64]
    betas: NDArray[np.float64]
    pose: NDArray[np.float64]
    trans: NDArray[np.float64]
    scan_names: NDArray[np.str_]


def load_size_pairs(path: str | os.PathLike[str], allow_pickle: bool = False) -> SizerPairs:
    """Read a SizerNet pairs file (`{trans,betas,pose,size,scan_name}{0,1,2}`)."""
    content = _open(path, allow_pickle)
    keys = tuple(
        f"{name}{k}" for k in range(3) for name in ("trans", "betas", "pose", "size", "scan_name")
    )
    _require(content, keys, path)
    sizes = np.stack([np.asarray(content[f"size{k}"]).astype(np.int64) for k in range(3)], axis=1)
    if sizes.min() < 0 or sizes.max() > 3:
        raise ValueError(
            f"{path}: sizes must be 0..3 (S, M, L, XL), found {sorted(set(sizes.ravel().tolist()))}"
        )
    return SizerPairs(
        sizes=sizes,
        betas=np.stack(
            [np.asarray(content[f"betas{k}"], dtype=np.float64) for k in range(3)], axis=1
        ),
        pose=np.stack([_pose(content[f"pose{k}"]) for k in range(3)], axis=1),
        trans=np.stack(
            [np.asarray(content[f"trans{k}"], dtype=np.float64) for k in range(3)], axis=1
        ),
        scan_names=np.stack(
            [np.asarray(content[f"scan_name{k}"]).astype(str) for k in range(3)], axis=1
        ),
    )


def load_scan(root: str | os.PathLike[str], subject: str, scan: str) -> tuple[Mesh, Path | None]:
    """A scan mesh `scans/dataset/{subject}/{scan}/model_0.8.obj` under
    `root`, and the path of its UV segmentation image if one is there."""
    folder = Path(root) / "scans" / "dataset" / subject / scan
    mesh = load_mesh(folder / "model_0.8.obj")
    images = sorted(p for p in folder.iterdir() if p.suffix.lower() in (".png", ".jpg", ".jpeg"))
    return mesh, (images[0] if images else None)
