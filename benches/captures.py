"""Registration of captures as real scans come: poses beyond the A-pose,
any orientation (with the floor turned with the person, or none), shapes
at the edges of the shape distribution, depth cameras with occlusion,
other units, a hair bun, noise. Each is
made from a posed, shaped body with a known answer (the body itself: the
captures here are bare, so every vertex is skin) and registered as
`sizer register` does; the table gives, per capture, the phase times and:

- scan -> registration mean and p95 (mm),
- scan -> smooth body: each scan point on skin (within 3 cm of the true
  body; not the floor, not the bun's hair) to the smooth body, mean and the
  worst 10 cm patch of the scan (mm),
- smooth body -> truth: the smooth body's distance to the true body, mean
  and the worst 10 cm patch (mm; the unseen soles and holes count here),
- correspondence: registration vertex to the true vertex, mean (mm),
- joints: the fitted joints' mean distance to the true ones (mm),
- how far the root's up and facing are turned off the true ones (°; a
  bend can sit in the pelvis or the spine, so a few tens of degrees of
  "up" are no failure where the joints agree).

Clothed captures (`--dataset DIR`, a dataset of sewn outfits such as the
full v2 packs unpacked, or `sizer data synth --preset tiny`): a sample's
registration (SMPL+D of the draped outfit) moved into another pose
(`sizer.body.poses.reposed`), captured the same ways and registered as
clothing (not bare); the truth is the reposed registration, and the smooth
body is compared with the sample's body in that pose (scan -> smooth body
is left out: the scan is cloth).

    python benches/captures.py [--cases NAME...] [--seed 0] [--dataset DIR [--sample 0]]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from sizer import body
from sizer.body import REGIONS
from sizer.body.poses import Subject, named_pose, posed_subject, reposed
from sizer.data.synth.capture import Capture, camera_cloud, hair_bun, scanner_mesh
from sizer.data.synth.scan import scan_like
from sizer.frames import UNITS
from sizer.geometry import MeshBVH, PointTree, axis_angle_to_matrix
from sizer.registration import register

PHASES = ("prepare", "facing", "coarse", "fine", "offsets")
PATCH = 0.1  # m
# m: scan points this close to the bun's own vertices are its hair (the
# ball's vertices lie about 1.2 cm apart).
HAIR = 0.015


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
    clothed: bool = False  # a sample of --dataset, reposed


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
    "tilted-floor": Case(orientation="tilted"),
    "lying-floor": Case(orientation="lying"),
    "any-floor": Case(orientation="any"),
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
    "clothed": Case(clothed=True),
    "clothed-walk": Case(clothed=True, pose="walk"),
    "clothed-arms-up": Case(clothed=True, pose="arms-up"),
    "clothed-bend-forward": Case(clothed=True, pose="bend-forward", orientation="any", floor=False),
    "clothed-one-camera": Case(clothed=True, kind="camera"),
    "clothed-three-cameras": Case(clothed=True, kind="cameras", pose="walk"),
}


def clothed_subject(model: Any, sample: Any, pose: str) -> tuple[Subject, Subject]:
    """A dataset sample's registration and body moved into `pose` (their
    root as the sample's)."""
    target = named_pose(model, pose)
    target[0] = sample["pose"][0]
    return reposed(model, sample["betas"], sample["pose"], sample["registration"], target)


def capture(
    model: Any, case: Case, seed: int, sample: Any = None
) -> tuple[Capture, np.ndarray, dict[str, Any]]:
    """The capture and the true registration (V, 3) in the body frame, and
    joints; a clothed case needs a dataset `sample`."""
    if case.clothed:
        subject, _ = clothed_subject(model, sample, case.pose)
    else:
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


def evaluate(model: Any, case: Case, seed: int, sample: Any = None) -> dict[str, Any]:
    made, truth, joints = capture(model, case, seed, sample)
    true_body = truth if not case.clothed else clothed_subject(model, sample, case.pose)[1].vertices
    started = time.perf_counter()
    try:
        # The bare captures are said to be so, as `sizer register --bare`.
        registration = register(made.vertices, made.faces, body=model, bare=not case.clothed)
    except ValueError as error:
        return {"refused": str(error), "total": time.perf_counter() - started}
    total = time.perf_counter() - started
    mapped = registration.to_scan(registration.vertices)
    correspondence = np.linalg.norm(mapped - made.from_body(truth), axis=1)
    # In the body frame the true body is the scan's: compare the smooth body
    # with it directly (the bare scan's surface, holes and all).
    to_body = registration.scan_to_body
    true_in_body = made.from_body(true_body) @ to_body[:3, :3].T + to_body[:3, 3]
    smooth = registration.body_vertices.astype(np.float64)
    gaps = MeshBVH(true_in_body, model.faces.numpy()).closest_points(smooth).distances
    # Up and facing: the root's rotation, fitted and true, in the capture.
    scale = np.cbrt(np.linalg.det(made.to_capture[:3, :3]))
    root = np.asarray(sample["pose"][0]) if case.clothed else named_pose(model, case.pose)[0]
    true_root = made.to_capture[:3, :3] / scale @ axis_angle_to_matrix(root)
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
    seen_mean = seen_patch = float("nan")  # clothed: the scan is cloth, not the body
    if not case.clothed:
        scan_in_body = made.vertices @ to_body[:3, :3].T + to_body[:3, 3]
        faces = model.faces.numpy()
        on_person = MeshBVH(true_in_body, faces).closest_points(scan_in_body).distances
        skin = on_person < 0.03
        if case.bun:
            # The bun is hair, not skin: no body reaches it, nor should.
            bun = hair_bun(truth, faces, joints["head"])[0][len(truth) :]
            bun_in_body = made.from_body(bun) @ to_body[:3, :3].T + to_body[:3, 3]
            skin &= PointTree(bun_in_body).nearest(scan_in_body, 1).distances[:, 0] > HAIR
        seen = scan_in_body[skin]
        seen_gaps = MeshBVH(smooth, faces).closest_points(seen).distances
        # About the body's own density (1 cm apart), so 64 neighbours span a patch.
        thinned = np.random.default_rng(0).permutation(len(seen))[:15_000]
        seen_patch, _ = _worst_patch(seen[thinned], seen_gaps[thinned])
        seen_mean = float(seen_gaps.mean())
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
        "seen_mean": 1000 * seen_mean,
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
    parser.add_argument("--dataset", help="a dataset of sewn outfits, for the clothed cases")
    parser.add_argument("--sample", type=int, default=0, help="which of its samples")
    args = parser.parse_args()
    model = body.load()
    sample = None
    if args.dataset is not None:
        from sizer.data import read_manifest

        entry = read_manifest(args.dataset).samples[args.sample]
        sample = dict(np.load(f"{args.dataset}/{entry.file}"))
        print(f"clothed cases: {entry.id}\n")
    elif any(CASES[name].clothed for name in args.cases):
        args.cases = [name for name in args.cases if not CASES[name].clothed]
        print("clothed cases left out: give --dataset\n")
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
        row = evaluate(model, case, args.seed, sample)
        if "refused" in row:
            print(f"| {name} | refused: {row['refused']} |", flush=True)
            continue
        print(
            f"| {name} | {row['points']} | "
            + " | ".join(f"{row[phase]:.1f}" for phase in PHASES)
            + f" | {row['total']:.1f} | {row['scan_mean']:.1f} / {row['scan_p95']:.1f} | "
            + (
                "– | "
                if np.isnan(row["seen_mean"])
                else f"{row['seen_mean']:.1f} / {row['seen_patch']:.1f} | "
            )
            + f"{row['body_mean']:.1f} / {row['body_patch']:.1f} ({row['patch_region']}) | "
            f"{row['correspondence']:.1f} | "
            f"{row['joints']:.0f} | {row['up_error']:.0f} / {row['facing_error']:.0f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
