"""`sizer register`: a raw scan file to the body model, and the files that
show it (the registration is computed once; these writers only render)."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw

from sizer.body import BodyModel
from sizer.registration import Registration

__all__ = ["load_scan_file", "registration_summary", "write_registration"]

SCAN_COLOUR = (0.62, 0.64, 0.68)
POINT_SIZE = 0.004  # m: half-width of the marker drawn for a cloud point
HEAT_RANGE = 0.02  # m: distances at or above this are drawn fully red
DRAWN_POINTS = 100_000  # a bigger cloud is drawn from a random subset (at this size, no loss)


def load_scan_file(path: str | os.PathLike[str]) -> tuple[NDArray[np.float32], NDArray[Any] | None]:
    """A scan's vertices and faces (None for a point cloud: an .obj or .ply
    with vertices only)."""
    from sizer import io

    mesh = io.load_mesh(path)
    if len(mesh.vertices) == 0:
        raise ValueError(f"{path}: the file has no vertices")
    return mesh.vertices, (mesh.faces if len(mesh.faces) else None)


def registration_summary(registration: Registration) -> dict[str, Any]:
    """What `registration.json` holds: parameters, frame, residuals (mm)."""
    residuals = 1000.0 * registration.residuals.astype(np.float64)
    body = 1000.0 * registration.body_residuals.astype(np.float64)
    return {
        "betas": registration.betas.tolist(),
        "pose": registration.pose.tolist(),
        "trans": [0.0, 0.0, 0.0],
        "scan_to_body": registration.scan_to_body.tolist(),
        "units": registration.units,
        "up": registration.up,
        "residual_mm": {
            "mean": round(float(residuals.mean()), 2),
            "median": round(float(np.median(residuals)), 2),
            "p95": round(float(np.percentile(residuals, 95)), 2),
            "max": round(float(residuals.max()), 2),
        },
        "body_residual_mm": {
            "mean": round(float(body.mean()), 2),
            "p95": round(float(np.percentile(body, 95)), 2),
        },
        "unexplained": round(registration.unexplained, 4),
        "converged": registration.converged,
        "message": registration.message,
        "removed": registration.removed,
        "headings": {
            f"{degrees:g}": round(score, 5) for degrees, score in registration.headings.items()
        },
        "seconds": {name: round(value, 2) for name, value in registration.seconds.items()},
    }


def _cloud_markers(points: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Two small crossed triangles at each point, one facing the front view
    and one the side view, so a cloud renders from both."""
    front = [[-1.0, 0.0, -0.6], [1.0, 0.0, -0.6], [0.0, 0.0, 1.0]]
    side = [[0.0, -1.0, -0.6], [0.0, 1.0, -0.6], [0.0, 0.0, 1.0]]
    offsets = POINT_SIZE * np.array(front + side)
    corners = points[:, None, :] + offsets[None]  # (P, 6, 3)
    faces = np.arange(6 * len(points)).reshape(-1, 3)
    return corners.reshape(-1, 3), faces


def _heat(distances: NDArray[np.floating[Any]]) -> NDArray[np.float64]:
    """Per-vertex colours: blue on the scan, red at `HEAT_RANGE` and beyond."""
    share = np.clip(np.asarray(distances, np.float64) / HEAT_RANGE, 0.0, 1.0)[:, None]
    colours: NDArray[np.float64] = (1 - share) * np.array([0.2, 0.45, 0.85]) + share * np.array(
        [0.9, 0.2, 0.15]
    )
    return colours


def write_registration(
    out: str | os.PathLike[str],
    registration: Registration,
    scan_vertices: NDArray[np.floating[Any]],
    scan_faces: NDArray[Any] | None,
    body: BodyModel,
) -> list[str]:
    """Write OUT/registration.obj, body.obj (the smooth body),
    registration.json and registration.png (the scan, the registration
    over it, and the registration coloured by its distance to the scan;
    front and side). Returns the names written."""
    from sizer import io, viz
    from sizer.geometry import MeshBVH, PointTree

    root = Path(out)
    root.mkdir(parents=True, exist_ok=True)
    faces = body.faces.numpy()
    io.save_mesh(root / "registration.obj", registration.vertices, faces)
    io.save_mesh(root / "body.obj", registration.body_vertices, faces)
    (root / "registration.json").write_text(
        json.dumps(registration_summary(registration), indent=1) + "\n"
    )
    to_body = registration.scan_to_body
    scan = np.asarray(scan_vertices, np.float64) @ to_body[:3, :3].T + to_body[:3, 3]
    if scan_faces is not None:
        scan_layer = viz.Layer(scan, np.asarray(scan_faces), SCAN_COLOUR)
        distances = MeshBVH(scan, scan_faces).closest_points(registration.vertices).distances
    else:
        drawn = scan
        if len(scan) > DRAWN_POINTS:
            drawn = scan[np.random.default_rng(0).choice(len(scan), DRAWN_POINTS, replace=False)]
        scan_layer = viz.Layer(*_cloud_markers(drawn), SCAN_COLOUR)
        distances = PointTree(scan).nearest(registration.vertices, 1).distances[:, 0]
    heat = viz.Layer(registration.vertices, faces, _heat(distances))
    over = viz.Layer(registration.vertices, faces, (0.85, 0.68, 0.55))
    everything = np.concatenate([scan, registration.vertices])
    bounds = (everything.min(0), everything.max(0))
    size = 420
    panels = [viz.render([scan_layer], view, size, bounds=bounds) for view in ("front", "side")] + [
        viz.render([heat], view, size, bounds=bounds) for view in ("front", "side")
    ]
    panels.insert(2, viz.render([scan_layer, over], "front", size, bounds=bounds))
    captions = (
        "scan, front",
        "scan, side",
        "registration over the scan",
        f"distance to the scan: blue 0, red {1000 * HEAT_RANGE:.0f} mm",
        "the same, side",
    )
    sheet = Image.new("RGB", (size * len(panels), size), (255, 255, 255))
    draw = ImageDraw.Draw(sheet)
    for index, (panel, caption) in enumerate(zip(panels, captions, strict=True)):
        sheet.paste(panel, (index * size, 0))
        draw.text((index * size + 8, 6), caption, fill=(0, 0, 0))
    sheet.save(root / "registration.png")
    return ["registration.obj", "body.obj", "registration.json", "registration.png"]
