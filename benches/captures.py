"""Registration of captures as real scans come: poses beyond the A-pose,
any orientation, shapes at the edges of the shape distribution, depth
cameras with occlusion, other units, a hair bun, no floor, noise. Each is
made from a posed, shaped body with a known answer (the body itself: the
captures here are bare, so every vertex is skin) and registered as
`sizer register` does; the table gives, per capture, the phase times and:

- scan -> registration mean and p95 (mm),
- scan -> smooth body: each scan point's distance to the smooth body, mean
  and the worst 10 cm patch of the scan (mm),
- smooth body -> truth: the smooth body's distance to the true body, mean
  and the worst 10 cm patch (mm; the unseen soles and holes count here),
- correspondence: registration vertex to the true vertex, mean (mm),
- joints: the fitted joints' mean distance to the true ones (mm),
- how far the root's up and facing are turned off the true ones (°; a
  bend can sit in the pelvis or the spine, so a few tens of degrees of
  "up" are no failure where the joints agree).

    python benches/captures.py [--cases NAME...] [--seed 0]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from sizer import body
from sizer.body import REGIONS
from sizer.body.poses import named_pose, posed_subject
from sizer.data.synth.capture import Capture, camera_cloud, hair_bun, scanner_mesh
from sizer.data.synth.scan import scan_like
from sizer.frames import UNITS
from sizer.geometry import MeshBVH, PointTree, axis_angle_to_matrix
from sizer.registration import register

PHASES = ("prepare", "facing", "coarse", "fine", "offsets")
PATCH = 0.1  # m


@dataclass(frozen=True)
class Case:
    pose: str = "a-pose"
    shape: str = "mean"
    kind: str = "mesh"  # "mesh", "camera", "cameras" (three)
    orientation: str = "upright"
    units: str = "mm"
    floor: bool = True
    bun: bool = False
    noise: float = 0.0


CASES = {
    "a-pose": Case(),
    "t-pose": Case(pose="t-pose"),
    "arms-up": Case(pose="arms-up"),
    "arms-down": Case(pose="arms-down"),
    "bend-forward": Case(pose="bend-forward"),
    "walk": Case(pose="walk"),
    "sit": Case(pose="sit"),
    "tilted": Case(orientation="tilted", floor=False),
    "lying": Case(orientation="lying", floor=False),
    "upside-down": Case(orientation="upside-down", floor=False),
    "any-orientation": Case(orientation="any", floor=False),
    "heavy": Case(shape="heavy"),
    "heavier": Case(shape="heavier"),
    "slim": Case(shape="slim"),
    "tall-slim": Case(shape="tall-slim"),
    "short-heavy": Case(shape="short-heavy"),
    "one-camera": Case(kind="camera"),
    "three-cameras": Case(kind="cameras"),
    "camera-bend-forward": Case(pose="bend-forward", kind="camera", orientation="any"),
    "camera-bend-upright": Case(pose="bend-forward", kind="camera"),
    "centimetres": Case(units="cm"),
    "metres-no-floor": Case(units="m", floor=False),
    "inches": Case(units="in"),
    "bun": Case(bun=True),
    "noise-2mm": Case(noise=0.002),
}


def capture(model: Any, case: Case, seed: int) -> tuple[Capture, np.ndarray, dict[str, Any]]:
    """The capture and the true body (V, 3) in the body frame, and joints."""
    subject = posed_subject(model, case.pose, case.shape)
    truth, joints = subject.vertices, subject.joints
    faces = model.faces.numpy().astype(np.int64)
    surface, surface_faces = truth, faces
    if case.bun:
        surface, surface_faces = hair_bun(truth, faces, joints["head"])
    if case.kind == "mesh":
        scan_vertices, scan_faces = scan_like(surface, surface_faces, seed=seed)
        made = scanner_mesh(
            scan_vertices,
            scan_faces,
            joints,
            seed=seed,
            orientation=case.orientation,
            units=case.units,
            floor=case.floor,
            noise=case.noise,
        )
    else:
        made = camera_cloud(
            surface,
            surface_faces,
            seed=seed,
            cameras=1 if case.kind == "camera" else 3,
            orientation=case.orientation,
            units=case.units,
        )
    return made, truth, joints


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    cosine = a @ b / np.linalg.norm(a) / np.linalg.norm(b)
    return float(np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0))))


def _worst_patch(points: np.ndarray, gaps: np.ndarray) -> tuple[float, int]:
    """The largest mean gap over PATCH-sized neighbourhoods (m), and the
    vertex at its centre."""
    tree = PointTree(points.astype(np.float32))
    step = max(1, len(points) // 2000)
    near = tree.nearest(points[::step].astype(np.float32), 64)
    means = [
        gaps[index][dist < PATCH / 2].mean()
        for index, dist in zip(near.indices, near.distances, strict=True)
    ]
    worst = int(np.argmax(means))
    return float(means[worst]), worst * step


def evaluate(model: Any, case: Case, seed: int) -> dict[str, Any]:
    made, truth, joints = capture(model, case, seed)
    started = time.perf_counter()
    try:
        # The captures are of the bare body: said so, as `sizer register --bare`.
        registration = register(made.vertices, made.faces, body=model, bare=True)
    except ValueError as error:
        return {"refused": str(error), "total": time.perf_counter() - started}
    total = time.perf_counter() - started
    mapped = registration.to_scan(registration.vertices)
    correspondence = np.linalg.norm(mapped - made.from_body(truth), axis=1)
    # In the body frame the true body is the scan's: compare the smooth body
    # with it directly (the bare scan's surface, holes and all).
    to_body = registration.scan_to_body
    true_in_body = made.from_body(truth) @ to_body[:3, :3].T + to_body[:3, 3]
    smooth = registration.body_vertices.astype(np.float64)
    gaps = MeshBVH(true_in_body, model.faces.numpy()).closest_points(smooth).distances
    # Up and facing: the root's rotation, fitted and true, in the capture.
    scale = np.cbrt(np.linalg.det(made.to_capture[:3, :3]))
    true_root = (
        made.to_capture[:3, :3] / scale @ axis_angle_to_matrix(named_pose(model, case.pose)[0])
    )
    to_scan = np.linalg.inv(registration.scan_to_body[:3, :3])
    fitted_root = (
        to_scan / np.cbrt(np.linalg.det(to_scan)) @ axis_angle_to_matrix(registration.pose[0])
    )
    up_error, facing_error = (
        _angle(fitted_root @ axis, true_root @ axis) for axis in (np.eye(3)[2], -np.eye(3)[1])
    )
    patch, patch_centre = _worst_patch(smooth, gaps)
    # And as the scan sees it: each scan point (not the floor) to the smooth
    # body, worst over 10 cm patches of the scan (soles and holes, unseen,
    # do not count here).
    scan_in_body = made.vertices @ to_body[:3, :3].T + to_body[:3, 3]
    on_person = MeshBVH(true_in_body, model.faces.numpy()).closest_points(scan_in_body).distances
    seen = scan_in_body[on_person < 0.03]
    seen_gaps = MeshBVH(smooth, model.faces.numpy()).closest_points(seen).distances
    # About the body's own density (1 cm apart), so 64 neighbours span a patch.
    thinned = np.random.default_rng(0).permutation(len(seen))[:15_000]
    seen_patch, _ = _worst_patch(seen[thinned], seen_gaps[thinned])
    fitted_joints = registration.to_scan(registration.joints)
    true_joints = made.from_body(np.stack([joints[name] for name in model.joint_names]))
    joint_error = np.linalg.norm(fitted_joints - true_joints, axis=1).mean()
    return {
        "points": len(made.vertices),
        **{phase: registration.seconds.get(phase, 0.0) for phase in PHASES},
        "total": total,
        "scan_mean": 1000 * float(registration.residuals.mean()),
        "scan_p95": 1000 * float(np.percentile(registration.residuals, 95)),
        "body_mean": 1000 * float(gaps.mean()),
        "body_patch": 1000 * patch,
        "seen_mean": 1000 * float(seen_gaps.mean()),
        "seen_patch": 1000 * seen_patch,
        "patch_region": REGIONS[int(model.region_labels[patch_centre])],
        # In the capture's units: to millimetres.
        "correspondence": float(correspondence.mean()) * UNITS[case.units] * 1000.0,
        "units": registration.units,
        "up_error": up_error,
        "facing_error": facing_error,
        "joints": float(joint_error) * UNITS[case.units] * 1000.0,
        "converged": registration.converged,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    model = body.load()
    print(
        "| capture | points | "
        + " | ".join(PHASES)
        + " | total (s) | scan→reg mean / p95 (mm) | scan→body mean / worst patch (mm) "
        "| body→truth mean / worst patch (mm) "
        "| correspondence (mm) | joints (mm) | up / facing off (°) |"
    )
    print("|---|---:|" + "---:|" * (len(PHASES) + 7))
    for name in args.cases:
        case = CASES[name]
        row = evaluate(model, case, args.seed)
        if "refused" in row:
            print(f"| {name} | refused: {row['refused']} |", flush=True)
            continue
        print(
            f"| {name} | {row['points']} | "
            + " | ".join(f"{row[phase]:.1f}" for phase in PHASES)
            + f" | {row['total']:.1f} | {row['scan_mean']:.1f} / {row['scan_p95']:.1f} | "
            f"{row['seen_mean']:.1f} / {row['seen_patch']:.1f} | "
            f"{row['body_mean']:.1f} / {row['body_patch']:.1f} ({row['patch_region']}) | "
            f"{row['correspondence']:.1f} | "
            f"{row['joints']:.0f} | {row['up_error']:.0f} / {row['facing_error']:.0f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
