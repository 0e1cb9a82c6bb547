"""Build sizer's embedded default body model from the PyPI package `anny`.

Anny (NAVER, Apache-2.0; mesh, targets, rig and weights from MakeHuman, CC0)
is a free parametric human. This script turns it into an SMPL-layout model
that `sizer.body.load("default")` reads without `anny` installed:

1. topology `anny-noeyes-notongue` (one closed mesh, 13,348 vertices), its
   A-pose rest shape, linear blend skinning;
2. rest shapes of adults sampled from anny's own calibrated shape
   distribution (morphological age 18-75), PCA with σ-scaled components so
   β has unit variance; the number of components is the smallest whose
   held-out reconstruction error on torso, arms and legs has p95 ≤ 1 mm;
3. the 104 anny bones merged into SMPL's 24 joints (toes, fingers, eyes and
   twist bones folded into the joint that moves their segment), skinning
   weights summed accordingly, joint positions regressed from vertices by a
   least-squares fit to anny's bone heads over the sampled shapes;
4. region labels from the dominant joint, faces, the β distribution.

    python training/convert_anny.py --out src/sizer/body/assets/default_body.npz

Needs `anny==0.6.2` (a dev dependency). First run builds anny's cache
(~1 minute, ~800 MB under ANNY_CACHE_DIR).
"""

from __future__ import annotations

import argparse
import logging
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from sizer.body.data import REGIONS, SMPL_JOINT_NAMES, regions_from_weights

logger = logging.getLogger("convert_anny")

TOPOLOGY = "anny-noeyes-notongue"
ADULT_AGE = (18.0, 75.0)
# Regions whose reconstruction decides the number of shape components:
# where garments sit.
GARMENT_REGIONS = ("torso", "upper_arm", "lower_arm", "hips", "thigh", "shin")
MAX_P95_MM = 1.0

# SMPL joint -> (the anny bone whose head is the joint, all bones merged in).
# Each merged bone moves rigidly with its joint: a pose of the default model
# leaves toes, fingers, eyes and twist bones straight.
SIDED = {
    "hip": ("upperleg01", ["upperleg01", "upperleg02"]),
    "knee": ("lowerleg01", ["lowerleg01", "lowerleg02"]),
    "ankle": ("foot", ["foot"]),
    # The big toe has two phalanges, the others three.
    "foot": (
        "toe3-1",
        ["toe1-1", "toe1-2"] + [f"toe{t}-{p}" for t in range(2, 6) for p in (1, 2, 3)],
    ),
    "collar": ("clavicle", ["clavicle", "shoulder01"]),
    "shoulder": ("upperarm01", ["upperarm01", "upperarm02"]),
    "elbow": ("lowerarm01", ["lowerarm01", "lowerarm02"]),
    "wrist": ("wrist", ["wrist"]),
    "hand": (
        "finger3-1",
        [f"metacarpal{m}" for m in range(1, 5)]
        + [f"finger{f}-{p}" for f in range(1, 6) for p in range(1, 4)],
    ),
}
CENTRAL = {
    "pelvis": ("root", ["root", "pelvis.L", "pelvis.R"]),
    "spine1": ("spine05", ["spine05", "spine04"]),
    "spine2": ("spine03", ["spine03"]),
    "spine3": ("spine02", ["spine02", "spine01"]),
    "neck": ("neck01", ["neck01", "neck02", "neck03"]),
    "head": ("head", ["head", "eye.L", "eye.R"]),
}
SMPL_PARENTS = np.array(
    [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21]
)


def joint_bones(joint: str) -> tuple[str, list[str]]:
    """The head bone and merged bones of an SMPL joint, in anny's names."""
    if joint in CENTRAL:
        return CENTRAL[joint]
    side, part = joint.split("_", 1)
    suffix = ".L" if side == "left" else ".R"
    head, bones = SIDED[part]
    return head + suffix, [bone + suffix for bone in bones]


def build_anny() -> Any:
    import anny

    model = anny.Anny(topology=TOPOLOGY, skinning_method="lbs")
    return model.double()


def sample_adults(model: Any, count: int, seed: int) -> dict[str, torch.Tensor]:
    from anny.shape_distribution import SimpleShapeDistribution

    torch.manual_seed(seed)
    ages = torch.distributions.Uniform(
        torch.tensor(ADULT_AGE[0], dtype=torch.float64),
        torch.tensor(ADULT_AGE[1], dtype=torch.float64),
    )
    distribution = SimpleShapeDistribution(model, morphological_age_distribution=ages)
    _, phenotypes = distribution.sample(count)
    return dict(phenotypes)


@dataclass(frozen=True)
class RestShapes:
    """Attributes:
    vertices: (N, V, 3) A-pose rest vertices.
    heads: (N, 104, 3) rest bone heads.
    bone_poses: (N, 104, 4, 4) rest bone poses.
    """

    vertices: NDArray[np.float64]
    heads: NDArray[np.float64]
    bone_poses: NDArray[np.float64]


def rest_shapes(model: Any, phenotypes: dict[str, torch.Tensor], batch: int = 64) -> RestShapes:
    count = len(next(iter(phenotypes.values())))
    parts: list[tuple[NDArray[np.float64], ...]] = []
    with torch.no_grad():
        for start in range(0, count, batch):
            chunk = {k: v[start : start + batch] for k, v in phenotypes.items()}
            out = model(phenotype_kwargs=chunk)
            parts.append(
                tuple(
                    out[key].numpy()
                    for key in ("rest_vertices", "rest_bone_heads", "rest_bone_poses")
                )
            )
    return RestShapes(*(np.concatenate([p[i] for p in parts]) for i in range(3)))


@dataclass(frozen=True)
class ShapeSpace:
    """Attributes:
    mean: (V, 3) the template.
    directions: (V, 3, S) σ-scaled principal directions.
    sigmas: (S,) their standard deviations (m, over all 3 V coordinates).
    betas: (N, S) training shapes' coefficients (unit variance).
    """

    mean: NDArray[np.float64]
    directions: NDArray[np.float64]
    sigmas: NDArray[np.float64]
    betas: NDArray[np.float64]


def principal_components(vertices: NDArray[np.float64], count: int) -> ShapeSpace:
    samples = len(vertices)
    mean = vertices.mean(axis=0)
    centred = (vertices - mean).reshape(samples, -1)  # (N, 3 V)
    _, singular, rows = np.linalg.svd(centred, full_matrices=False)
    sigmas = singular[:count] / np.sqrt(samples - 1)
    directions = (rows[:count].T * sigmas).reshape(*mean.shape, count)  # (V, 3, S)
    betas = centred @ rows[:count].T / sigmas  # (N, S)
    return ShapeSpace(mean, directions, sigmas, betas)


def project(space: ShapeSpace, shapes: NDArray[np.float64]) -> NDArray[np.float64]:
    """Least-squares β (N, S) of `shapes` (N, V, 3) in `space`."""
    directions = space.directions.reshape(-1, space.directions.shape[-1])
    centred = (shapes - space.mean).reshape(len(shapes), -1)
    solution = np.linalg.lstsq(directions, centred.T, rcond=None)[0]
    return np.asarray(solution.T, dtype=np.float64)


def reconstruction_errors(
    space: ShapeSpace, held_out: NDArray[np.float64], count: int
) -> NDArray[np.float64]:
    """Per-vertex reconstruction error (N, V) in metres with `count` components."""
    truncated = ShapeSpace(
        space.mean, space.directions[..., :count], space.sigmas[:count], space.betas[:, :count]
    )
    rebuilt = np.einsum("vcs,ns->nvc", truncated.directions, project(truncated, held_out))
    return np.linalg.norm(held_out - space.mean - rebuilt, axis=-1)


def merged_weights(model: Any) -> NDArray[np.float64]:
    """(V, 24) skinning weights: each anny bone's weight added to its joint."""
    labels = list(model.bone_labels)
    bone_to_joint = np.full(len(labels), -1)
    for joint, name in enumerate(SMPL_JOINT_NAMES):
        for bone in joint_bones(name)[1]:
            bone_to_joint[labels.index(bone)] = joint
    unmapped = [labels[b] for b in np.flatnonzero(bone_to_joint < 0)]
    if unmapped:
        raise ValueError(f"anny bones without an SMPL joint: {unmapped}")
    indices = model.vertex_bone_indices.numpy()
    weights = model.vertex_bone_weights.numpy()
    merged = np.zeros((len(indices), len(SMPL_JOINT_NAMES)))
    np.add.at(merged, (np.arange(len(indices))[:, None], bone_to_joint[indices]), weights)
    return merged / merged.sum(axis=1, keepdims=True)


def joint_heads(model: Any, shapes: RestShapes) -> NDArray[np.float64]:
    """(N, 24, 3) rest joint positions: the head of each joint's head bone."""
    labels = list(model.bone_labels)
    bones = [labels.index(joint_bones(name)[0]) for name in SMPL_JOINT_NAMES]
    return shapes.heads[:, bones]


def fit_joint_regressor(
    space: ShapeSpace,
    betas: NDArray[np.float64],
    heads: NDArray[np.float64],
    support: int = 400,
) -> NDArray[np.float64]:
    """(24, V) rows summing to one, exact on the shape space.

    Joint positions are linear in anny's blend-shape coefficients, so over
    the training shapes they are fitted as `J(β) = J̄ + Σ β_i J_i`. Each row
    then takes the `support` vertices nearest its joint and, of all weights
    that map the template to `J̄` and every shape direction to its `J_i`,
    the one closest to uniform (minimum norm): `J_regressor · (T̄ + B_s(β))
    = J(β)` for every β.
    """
    count = betas.shape[1]
    mean_heads = heads.mean(axis=0)  # (24, 3)
    flat = np.linalg.lstsq(betas, (heads - mean_heads).reshape(len(heads), -1), rcond=None)[0]
    head_directions = flat.reshape(count, *mean_heads.shape)  # (S, 24, 3)
    regressor = np.zeros((len(mean_heads), len(space.mean)))
    for joint, centre in enumerate(mean_heads):
        chosen = np.argsort(np.linalg.norm(space.mean - centre, axis=1))[:support]
        basis = [space.mean[chosen]] + [space.directions[chosen, :, i] for i in range(count)]
        constraints = np.concatenate([shape.T for shape in basis] + [np.ones((1, support))])
        targets = np.concatenate(
            [centre] + [head_directions[i, joint] for i in range(count)] + [np.ones(1)]
        )
        uniform = np.full(support, 1.0 / support)
        correction = np.linalg.solve(constraints @ constraints.T, targets - constraints @ uniform)
        regressor[joint, chosen] = uniform + constraints.T @ correction
    return regressor


def convert(samples: int, held_out: int, seed: int, num_betas: int | None) -> dict[str, Any]:
    started = time.perf_counter()
    model = build_anny()
    logger.info("anny built in %.1f s", time.perf_counter() - started)
    phenotypes = sample_adults(model, samples + held_out, seed)
    shapes = rest_shapes(model, phenotypes)
    train, test = shapes.vertices[:samples], shapes.vertices[samples:]
    space = principal_components(train, count=min(60, samples - 1))
    weights = merged_weights(model)
    regions = regions_from_weights(weights, SMPL_JOINT_NAMES)
    garment = np.isin(regions, [REGIONS.index(r) for r in GARMENT_REGIONS])
    report = {}
    for count in (10, 16, 20, 24, 30, 40):
        errors = reconstruction_errors(space, test, count)[:, garment] * 1e3
        report[count] = (
            float(errors.mean()),
            float(np.percentile(errors, 95)),
            float(errors.max()),
        )
        logger.info("%2d components: mean %.3f mm, p95 %.3f mm, max %.3f mm", count, *report[count])
    if num_betas is None:
        num_betas = next((c for c, (_, p95, _) in report.items() if p95 <= MAX_P95_MM), 40)
    heads = joint_heads(model, shapes)
    betas = space.betas[:, :num_betas]
    space = ShapeSpace(
        space.mean, space.directions[..., :num_betas], space.sigmas[:num_betas], betas
    )
    regressor = fit_joint_regressor(space, betas, heads[:samples])
    rebuilt = space.mean + np.einsum("vcs,ns->nvc", space.directions, project(space, test))
    joint_error = (
        np.linalg.norm(np.einsum("jv,nvc->njc", regressor, rebuilt) - heads[samples:], axis=-1)
        * 1e3
    )
    logger.info(
        "joints of held-out shapes: mean %.3f mm, max %.3f mm",
        joint_error.mean(),
        joint_error.max(),
    )
    import anny

    return {
        "template": space.mean.astype(np.float32),
        "faces": model.get_triangular_faces().numpy().astype(np.int32),
        "shapedirs": space.directions.astype(np.float32),
        "weights": weights.astype(np.float32),
        "J_regressor": regressor.astype(np.float32),
        "parents": SMPL_PARENTS.astype(np.int64),
        "joint_names": np.array(SMPL_JOINT_NAMES),
        "region_labels": regions.astype(np.int8),
        "betas_mean": betas.mean(axis=0),
        "betas_cov": np.cov(betas, rowvar=False),
        "provenance": np.array(
            f"anny {anny.__version__}, topology {TOPOLOGY}, {samples} adults "
            f"(morphological age {ADULT_AGE[0]:g}-{ADULT_AGE[1]:g}) seed {seed}; "
            f"{num_betas} components; held-out p95 on garment regions "
            f"{report.get(num_betas, (0, float('nan'), 0))[1]:.3f} mm; held-out joints "
            f"mean {joint_error.mean():.3f} mm, max {joint_error.max():.3f} mm"
        ),
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--out", type=Path, default=Path("src/sizer/body/assets/default_body.npz"))
    parser.add_argument("--samples", type=int, default=600, help="adults for the PCA")
    parser.add_argument("--held-out", type=int, default=200, help="adults for the error report")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--num-betas", type=int, default=None, help="default: chosen by error")
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    arrays = convert(args.samples, args.held_out, args.seed, args.num_betas)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    temporary = args.out.with_suffix(".tmp.npz")
    np.savez_compressed(temporary, **arrays)
    temporary.replace(args.out)
    logger.info(
        "wrote %s (%.1f MB): %s", args.out, args.out.stat().st_size / 1e6, arrays["provenance"]
    )


if __name__ == "__main__":
    main()
