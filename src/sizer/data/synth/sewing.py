"""Sewing a pattern onto a body and draping it with newton's Style3D cloth
solver (generator v2).

The sewn mesh (`sizer.patterns.sew`) starts wrapped round the body with
its seams merged, so the cloth next to a seam that starts apart is
stretched. Two phases then make the garment:

1. **closing**: small steps (1/150 s) without gravity and with particle
   speeds capped, so the seams pull shut gently (at the normal step they
   closed so violently that cloth passed through limbs), until the cloth
   has stopped moving (99 % of the particles slower than 8 cm/s); a lower
   garment's waistband is held where it started meanwhile, or it would
   slide down;
2. **settling**: normal steps (1/30 s) under gravity until 99 % of the
   particles move slower than 1 cm/s, without the edge-triangle
   untangling the closing needs.

docs/dataset.md gives the phase times these settings were chosen by and
the data card before and after.

The rest shape is each triangle's flat panel coordinates.

A simulation can blow up: Style3D's step occasionally returns non-finite
positions (seen once, on the last steps of pushing a hood back on an XL
hoodie), and every step after that crawls, because the cloth's
self-collision tree then overlaps everything (minutes per step). Every
step is therefore checked: a hood push that goes bad is let go from its
last finite state, and any other blow-up raises `SimulationFailedError`
so the generator records the sample as failed instead of hanging or
writing garbage. A garment over its wall-time budget raises
`SimulationOverBudgetError` instead: wall time depends on the machine's
load, not only on the seed, so the generator leaves such a sample for the
next run rather than recording it as failed.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sizer.data.synth.drape import cloth_scene
from sizer.geometry import MeshBVH, vertex_normals

__all__ = [
    "SEWING",
    "Guide",
    "SewingResult",
    "SewingSettings",
    "SimulationFailedError",
    "SimulationOverBudgetError",
    "push_out",
    "simulate_sewing",
    "step_out",
]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class SewingSettings:
    """Simulation settings of generator v2 (SI units)."""

    # Closing: steps of 1/150 s (1/300 s before, twice as many steps for the
    # same cloth time); under the speed cap a seam moves at most 4 mm a
    # step, within the 8 mm the body's contacts reach.
    closing_dt: float = 1.0 / 150
    closing_steps: int = 75  # at most
    closing_speed: float = 0.6  # m/s: particle speeds are capped at this while closing
    closing_iterations: int = 4
    # The closing ends early once it is done: after at least
    # `closing_min_steps`, when the 99th percentile of the particle speeds
    # (checked every `closing_check` steps) is under `closing_done_speed`
    # (m/s; 0 runs every step).
    closing_min_steps: int = 20
    closing_check: int = 5
    closing_done_speed: float = 0.08
    # Whether the cloth's edge-triangle untangling runs while it settles
    # (a third of a step's time); the seams close with it on, and contacts
    # keep the settling cloth from passing through itself either way.
    settle_untangling: bool = False
    settle_dt: float = 1.0 / 30
    settle_frames: int = 90  # at most
    min_settle_frames: int = 10
    settle_speed: float = 0.01  # m/s: settled when the 99th percentile is below
    iterations: int = 10
    linear_iterations: int = 5  # PCG iterations per solver iteration
    density: float = 0.18  # kg/m²
    stretch: tuple[float, float, float] = (100.0, 100.0, 30.0)  # N/m: u, v, shear
    bending: float = 5e-6
    particle_radius: float = 0.003
    contact_ke: float = 1.0e3
    contact_kd: float = 1.0e-3
    friction: float = 0.5
    contact_margin: float = 0.005  # m: contact detection gap beyond the particle radius
    start_clearance: float = 0.008  # m: start vertices closer to the body are pushed out to this
    spacing: float = 0.015  # m: edge length of the sewn meshes
    max_seconds: float = 600.0  # wall time one garment may take before it counts as failed


SEWING = SewingSettings()


@dataclass(frozen=True)
class Guide:
    """Vertices moved by hand between closing and settling, as a wearer
    pushes a hood back: each turns about `axis` through `pivot` by `angle`
    (rad) over `steps` steps of `dt` under gravity, drawing in towards the
    pivot to `reach` of its distance, while the rest of the cloth follows;
    then they are let go.

    Attributes:
        vertices: (k,) the guided vertices.
        pivot, axis: (3,) a point on the turning axis and its direction.
    """

    vertices: NDArray[np.int64]
    pivot: NDArray[np.float64]
    axis: NDArray[np.float64]
    angle: float
    steps: int = 90
    dt: float = 1.0 / 60
    reach: float = 1.0  # the guided vertices end this share of their distance from the axis


def _turned(
    points: NDArray[np.float64], pivot: NDArray[np.float64], axis: NDArray[np.float64], angle: float
) -> NDArray[np.float64]:
    """Points (n, 3) rotated by `angle` about the axis through `pivot`."""
    unit = axis / np.linalg.norm(axis)
    relative = points - pivot
    cos, sin = np.cos(angle), np.sin(angle)
    turned: NDArray[np.float64] = (
        pivot
        + relative * cos
        + np.cross(unit, relative) * sin
        + np.outer(relative @ unit, unit) * (1 - cos)
    )
    return turned


class SimulationFailedError(RuntimeError):
    """The cloth simulation blew up (non-finite positions) or ran over its
    wall-time budget; the garment has no usable drape."""


class SimulationOverBudgetError(SimulationFailedError):
    """The garment ran over its wall-time budget: on a busy machine the same
    seed may finish in time, so this is not a property of the sample."""


@dataclass(frozen=True)
class SewingResult:
    """Attributes:
    vertices: (N, 3) the draped garment.
    settled: whether the speed criterion was met; p99_speed (m/s) at the end.
    scene_seconds, closing_seconds, settle_seconds: wall time to build the
        cloth scene and of each phase.
    closing_steps: steps of the closing phase (fewer than the settings'
        most when it was done early).
    settle_frames: frames of the settling phase.
    guide_steps: steps of the guide done (fewer than asked when it was let
        go early because the simulation blew up).
    """

    vertices: NDArray[np.float32]
    settled: bool
    p99_speed: float
    closing_seconds: float
    settle_seconds: float
    settle_frames: int
    history: list[float] = field(default_factory=list)
    guide_steps: int = 0
    closing_steps: int = 0
    scene_seconds: float = 0.0


def push_out(
    vertices: NDArray[np.floating[Any]],
    faces: NDArray[np.integer[Any]],
    surface_vertices: NDArray[np.floating[Any]],
    surface_faces: NDArray[np.integer[Any]],
    clearance: float,
    reach: float = np.inf,
    rounds: int = 8,
    overshoot: float | None = None,
) -> tuple[NDArray[np.float64], int]:
    """Garment vertices behind a surface (the body, or a garment under this
    one) or nearer than `clearance` in front of it, moved out along the
    garment's own normals until they clear it (a few rounds of
    signed-distance steps). Moving along the garment's normals, not to the
    surface's closest points, keeps its triangles from collapsing where many
    vertices share one closest point. Only vertices within `reach` of the
    surface count: an open surface (a garment) has a front and a back only
    near itself.

    A vertex whose normal runs along a limb travels down it (a top's start
    had vertices 1.5 cm inside the upper arm pushed 10-40 cm, through the
    arm, and the cloth came out wrapped round it). With `overshoot`, for
    a closed surface: a vertex the normals carried farther than
    `overshoot` times the distance it had to clear goes to the surface's
    nearest point and `clearance` beyond instead.

    Returns the moved vertices and how many moved."""
    bvh = MeshBVH(surface_vertices, surface_faces)
    normals = vertex_normals(vertices, faces).astype(np.float64)
    start = np.array(vertices, dtype=np.float64)
    moved = start.copy()
    touched = np.zeros(len(vertices), dtype=bool)
    near_surface = bvh.closest_points(vertices).distances < reach
    first_need = None  # what each vertex had to clear: the first round's need
    for _ in range(rounds):
        need = clearance - bvh.signed_distances(moved).astype(np.float64)
        first_need = need if first_need is None else first_need
        near = (need > 1e-4) & near_surface
        if not near.any():
            break
        touched |= near
        moved[near] += need[near, None] * normals[near]
    if overshoot is not None and first_need is not None:
        travelled = np.linalg.norm(moved - start, axis=1)
        far = np.flatnonzero(touched & (travelled > overshoot * np.maximum(first_need, 1e-4)))
        if len(far):
            moved[far] = _clear_of_nearest(bvh, start[far], clearance)
    return moved, int(touched.sum())


def _clear_of_nearest(
    bvh: MeshBVH, points: NDArray[np.float64], clearance: float
) -> NDArray[np.float64]:
    """Each point moved to its nearest point on a closed surface and
    `clearance` out along the line between them."""
    nearest = bvh.closest_points(points).points.astype(np.float64)
    outward = nearest - points  # from behind the surface: out is towards it
    outward *= np.where(bvh.signed_distances(points) < 0, 1.0, -1.0)[:, None]
    outward /= np.maximum(np.linalg.norm(outward, axis=1, keepdims=True), 1e-12)
    placed: NDArray[np.float64] = nearest + clearance * outward
    return placed


def step_out(
    vertices: NDArray[np.floating[Any]],
    surface_vertices: NDArray[np.floating[Any]],
    surface_faces: NDArray[np.integer[Any]],
    clearance: float,
    rounds: int = 4,
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Vertices behind a closed surface (the body) moved to their nearest
    point on it and `clearance` beyond, a few rounds (a vertex stepped out
    of one limb can land in another); the rest stay put. A vertex moves
    at most its depth plus `clearance`, so no edge grows by more than
    twice that: for a handful of vertices a drape left in the body.
    (`push_out` along the garment's normals moved 13 vertices 1-2.6 cm
    inside a vest's armhole up to 20 cm, and their edges to 13x their
    rest length.)

    Returns the moved vertices and which were behind the surface."""
    bvh = MeshBVH(surface_vertices, surface_faces)
    moved = np.array(vertices, dtype=np.float64)
    behind = bvh.signed_distances(moved) < 0
    for _ in range(rounds):
        inside = np.flatnonzero(bvh.signed_distances(moved) < 0)
        if len(inside) == 0:
            break
        moved[inside] = _clear_of_nearest(bvh, moved[inside], clearance)
    return moved, behind


def _positions(scene: Any) -> NDArray[np.float32]:
    positions: NDArray[np.float32] = scene.current.particle_q.numpy()
    return positions


class _Watch:
    """Checks each step of one garment: finite positions, wall time."""

    def __init__(self, max_seconds: float) -> None:
        self.started = time.perf_counter()
        self.max_seconds = max_seconds

    def step(self, scene: Any, dt: float, phase: str, step: int) -> bool:
        """One step; False when it left non-finite positions."""
        scene.step(dt)
        if time.perf_counter() - self.started > self.max_seconds:
            raise SimulationOverBudgetError(
                f"over the {self.max_seconds:.0f} s budget in the {phase} phase (step {step})"
            )
        return bool(np.isfinite(_positions(scene)).all())

    def checked(self, scene: Any, dt: float, phase: str, step: int) -> None:
        if not self.step(scene, dt, phase, step):
            raise SimulationFailedError(f"non-finite positions in the {phase} phase (step {step})")


def _guide(scene: Any, masses: NDArray[np.float32], guide: Guide, watch: _Watch) -> int:
    """Turn the guided vertices step by step (held: zero mass), then let go.
    Returns the steps done: a step that blows up is undone and the guide
    let go there."""
    model = scene.model
    pinned = masses.copy()
    pinned[guide.vertices] = 0.0
    model.particle_mass.assign(pinned)
    first = _positions(scene)[guide.vertices].astype(np.float64)
    done = 0
    for step in range(1, guide.steps + 1):
        positions = _positions(scene)
        last_good = positions.copy()
        progress = step / guide.steps
        turned = _turned(first, guide.pivot, guide.axis, guide.angle * progress)
        positions[guide.vertices] = guide.pivot + (turned - guide.pivot) * (
            1.0 - (1.0 - guide.reach) * progress
        )
        scene.current.particle_q.assign(positions)
        velocity = scene.current.particle_qd.numpy()
        velocity[guide.vertices] = 0.0
        scene.current.particle_qd.assign(velocity)
        if not watch.step(scene, guide.dt, "guide", step):
            logger.warning("guide: non-finite positions at step %d; let go there", step)
            scene.current.particle_q.assign(last_good)
            break
        done = step
    model.particle_mass.assign(masses)
    scene.current.particle_qd.zero_()
    return done


def simulate_sewing(
    collider_vertices: NDArray[np.float32],
    collider_faces: NDArray[np.int32],
    start: NDArray[np.float64],
    faces: NDArray[np.int64],
    rest: NDArray[np.float64],
    stiffness_scale: NDArray[np.float64] | None = None,
    held: NDArray[np.int64] | None = None,
    settings: SewingSettings = SEWING,
    device: str = "cpu",
    guide: Guide | None = None,
) -> SewingResult:
    """Close the seams, then let the garment settle on a static collider.

    Args:
        collider_vertices, collider_faces: the body (and any garments under).
        start: (N, 3) start positions (outside the collider).
        faces: (F, 3) the sewn mesh; rest: (F, 3, 2) its panel coordinates.
        stiffness_scale: (F,) multiplies the stretch stiffness per face.
        held: vertices held in place while the seams close (a waistband).
        device: "cpu" or a warp CUDA device ("cuda", "cuda:0").
        guide: vertices to move by hand after closing (a hood pushed back).

    Raises:
        SimulationFailedError: the cloth blew up while closing or settling, or
            the garment took longer than `settings.max_seconds`.
    """
    started = time.perf_counter()
    scene = cloth_scene(
        collider_vertices, collider_faces, start, faces, rest, stiffness_scale, settings, device
    )
    scene_seconds = time.perf_counter() - started
    model, solver = scene.model, scene.solver
    masses = model.particle_mass.numpy()
    watch = _Watch(settings.max_seconds)

    started = time.perf_counter()
    model.set_gravity((0.0, 0.0, 0.0))
    solver.config.iterations = settings.closing_iterations
    if held is not None and len(held):
        pinned = masses.copy()
        pinned[held] = 0.0
        model.particle_mass.assign(pinned)
    for step in range(1, settings.closing_steps + 1):
        watch.checked(scene, settings.closing_dt, "closing", step)
        velocity = scene.current.particle_qd.numpy()
        speed = np.linalg.norm(velocity, axis=1)
        fast = speed > settings.closing_speed
        if fast.any():
            velocity[fast] *= (settings.closing_speed / speed[fast])[:, None]
            scene.current.particle_qd.assign(velocity)
        if (
            step >= settings.closing_min_steps
            and step % settings.closing_check == 0
            and float(np.percentile(np.minimum(speed, settings.closing_speed), 99))
            < settings.closing_done_speed
        ):
            break
    closing_steps = step
    closing_seconds = time.perf_counter() - started
    model.particle_mass.assign(masses)
    solver.config.iterations = settings.iterations
    scene.current.particle_qd.zero_()
    model.set_gravity((0.0, 0.0, -9.81))
    started = time.perf_counter()
    guide_steps = 0
    if guide is not None and len(guide.vertices):
        guide_steps = _guide(scene, masses, guide, watch)
    if not settings.settle_untangling and solver.collision is not None:
        solver.collision.stiff_ef = 0.0
    history: list[float] = []
    speed_p99 = float("inf")
    frame = 0
    for frame in range(1, settings.settle_frames + 1):
        watch.checked(scene, settings.settle_dt, "settling", frame)
        if frame % 5 == 0 or frame == settings.settle_frames:
            speed_p99 = scene.p99_speed()
            history.append(speed_p99)
            if speed_p99 < settings.settle_speed and frame >= settings.min_settle_frames:
                break
    return SewingResult(
        vertices=scene.current.particle_q.numpy().astype(np.float32),
        settled=speed_p99 < settings.settle_speed,
        p99_speed=speed_p99,
        closing_seconds=closing_seconds,
        settle_seconds=time.perf_counter() - started,
        settle_frames=frame,
        history=history,
        guide_steps=guide_steps,
        closing_steps=closing_steps,
        scene_seconds=scene_seconds,
    )
