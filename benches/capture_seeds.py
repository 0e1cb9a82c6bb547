"""How much a registration depends on the capture: one sample's scan-like
mesh made into scanner captures (`sizer.data.synth.capture.scanner_mesh`)
with different seeds (heading, position), each registered, its mean and
95th-percentile vertex error against the sample's true registration (mm)
and how far its left ankle lies above the true one (cm).

    python benches/capture_seeds.py DATASET [--sample 8] [--seeds 70 ... 80]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from sizer import body
from sizer.data.store import read_manifest
from sizer.data.synth.capture import scanner_mesh
from sizer.registration import register


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset", type=Path, help="a synthetic dataset with scans")
    parser.add_argument("--sample", type=int, default=8, help="index in the manifest")
    parser.add_argument("--seeds", nargs="+", type=int, default=list(range(70, 81)))
    args = parser.parse_args()
    model = body.load()
    entry = read_manifest(args.dataset).samples[args.sample]
    sample = np.load(args.dataset / entry.file)
    with torch.no_grad():
        posed = model(
            betas=torch.as_tensor(sample["betas"], dtype=torch.float32)[None],
            pose=torch.as_tensor(sample["pose"], dtype=torch.float32)[None],
            trans=torch.as_tensor(sample["trans"], dtype=torch.float32)[None],
        )
    joints = {name: posed.joints[0, i].double().numpy() for i, name in enumerate(model.joint_names)}
    ankle = model.joint_names.index("left_ankle")
    means = []
    print(f"{entry.id}: seed, mean error (mm), p95 (mm), ankle height error (cm)")
    for seed in args.seeds:
        capture = scanner_mesh(sample["scan/vertices"], sample["scan/faces"], joints, seed=seed)
        registration = register(capture.vertices, capture.faces, body=model)
        truth = capture.from_body(sample["registration"])  # millimetres, as the capture
        errors = np.linalg.norm(registration.to_scan(registration.vertices) - truth, axis=1)
        # The true ankle in the registration's body frame.
        to_body = registration.scan_to_body
        true_ankle = to_body[:3, :3] @ capture.from_body(joints["left_ankle"][None])[0]
        height = registration.joints[ankle, 2] - (true_ankle[2] + to_body[2, 3])
        means.append(float(errors.mean()))
        p95 = np.percentile(errors, 95)
        print(f"{seed:5d} {errors.mean():6.2f} {p95:6.1f} {100 * height:6.1f}")
    values = np.array(means)
    print(
        f"mean {values.mean():.2f} mm, range {values.min():.2f}-{values.max():.2f}, "
        f"{int((values > 9).sum())} of {len(values)} over 9 mm"
    )


if __name__ == "__main__":
    main()
