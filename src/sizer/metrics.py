"""The paper's evaluation metrics, `V_err` and `A_err`, and two fit measures
we add (penetration rate, mean signed gap), for one mesh `(m, 3)` or a
batch `(B, m, 3)`. Inputs are metres; reports are in millimetres and
percent, as in the paper's tables. Mesh objects (a sizer `Mesh`, a
`trimesh.Trimesh`) are accepted for vertices, and give their faces."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from sizer import _arrays
from sizer.geometry import signed_distances, surface_area, vertex_error

__all__ = ["a_err", "mean_gap", "penetration_rate", "v_err"]


def _batch(values: Any, name: str) -> tuple[NDArray[np.float32], bool]:
    array = _arrays.points(values, name)
    _arrays.require_nonempty(array, name)
    return (array[None], True) if array.ndim == 2 else (array, False)


def _out(values: NDArray[np.float64], single: bool) -> float | NDArray[np.float64]:
    return float(values[0]) if single else values


def v_err(predicted: Any, target: Any) -> float | NDArray[np.float64]:
    """`V_err`: mean per-vertex Euclidean distance between corresponding
    vertices, in millimetres (a float, or (B,) for batches)."""
    result = vertex_error(predicted, target)
    return 1000.0 * result if isinstance(result, float) else 1000.0 * np.asarray(result)


def a_err(predicted: Any, target: Any, faces: Any | None = None) -> float | NDArray[np.float64]:
    """`A_err`: the surface area's error relative to the ground truth,
    `100 |A(predicted) - A(target)| / A(target)` percent. `faces` may be
    left out when `predicted` is a mesh object."""
    if faces is None:
        parts = _arrays.mesh_parts(predicted) or _arrays.mesh_parts(target)
        faces = _arrays.required(parts and parts[1], "faces")
    prediction, single = _batch(predicted, "predicted")
    reference, _ = _batch(target, "target")
    if prediction.shape != reference.shape:
        raise ValueError(
            f"predicted {prediction.shape} and target {reference.shape} differ in shape"
        )
    predicted_area = np.asarray(surface_area(prediction, faces))
    target_area = np.asarray(surface_area(reference, faces))
    if np.any(target_area <= 0):
        raise ValueError("target: a mesh with zero surface area")
    return _out(100.0 * np.abs(predicted_area - target_area) / target_area, single)


def _signed(garment: Any, body: Any, body_faces: Any) -> tuple[NDArray[np.float64], bool]:
    """(B, m) signed distances of the garments to their bodies (one body
    serves a whole batch of garments)."""
    body, body_faces = _arrays.mesh_arrays(body, body_faces)
    vertices, single = _batch(garment, "garment")
    bodies, _ = _batch(body, "body")
    if len(bodies) == 1 and len(vertices) > 1:
        bodies = np.repeat(bodies, len(vertices), axis=0)
    distances = signed_distances(bodies, body_faces, vertices)
    return np.asarray(distances, dtype=np.float64), single


def penetration_rate(
    garment: Any, body: Any, body_faces: Any | None = None
) -> float | NDArray[np.float64]:
    """Share (0-1) of garment vertices inside the body (negative signed
    distance to its closed, outward-oriented surface). `garment` (m, 3) or
    (B, m, 3); `body` (V, 3) or (B, V, 3), or a mesh object without `body_faces`."""
    distances, single = _signed(garment, body, body_faces)
    return _out((distances < 0).mean(axis=1), single)


def mean_gap(garment: Any, body: Any, body_faces: Any | None = None) -> float | NDArray[np.float64]:
    """Mean signed distance (mm) of the garment's vertices to the body
    surface: how loose it sits; negative means mostly inside. Arguments as
    in `penetration_rate`."""
    distances, single = _signed(garment, body, body_faces)
    return _out(1000.0 * distances.mean(axis=1), single)
