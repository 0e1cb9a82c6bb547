"""Draping a garment on a static body with newton's Style3D cloth solver
(on the CPU), with the settings measured in docs/dataset.md (generator v1).

Style3D takes each triangle's rest shape in 2-D ("panel" coordinates): here
every triangle of the body-fitted template, flattened in its own plane with
axes across (girth) and along (length) the body segment, then scaled by
the size's grading factors. Bending rest is flat, so the cloth hangs and
folds instead of keeping the body's curvature.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "FAST",
    "ClothScene",
    "DrapeResult",
    "DrapeSettings",
    "Fabric",
    "cloth_scene",
    "drape",
    "panel_rest",
    "simulator",
]


@dataclass(frozen=True)
class DrapeSettings:
    """Simulation settings (SI units). Defaults are generator v1's fast ones."""

    dt: float = 1.0 / 15
    frames: int = 45
    iterations: int = 10
    linear_iterations: int = 10
    density: float = 0.18  # kg/m²
    stretch: tuple[float, float, float] = (100.0, 100.0, 30.0)  # N/m: girth, length, shear
    bending: float = 1e-6
    particle_radius: float = 0.003
    contact_ke: float = 1.0e3
    contact_kd: float = 1.0e-3
    friction: float = 0.5
    contact_margin: float = 0.005  # m: contact detection gap beyond the particle radius
    settle_speed: float = 0.01  # m/s: settled when the 99th percentile is below


FAST = DrapeSettings()


@dataclass(frozen=True)
class DrapeResult:
    """Attributes:
    vertices: (m, 3) draped garment.
    frames: frames simulated; settled: whether the speed criterion was met.
    p99_speed: final 99th-percentile particle speed (m/s); seconds: wall time.
    """

    vertices: NDArray[np.float32]
    frames: int
    settled: bool
    p99_speed: float
    seconds: float
    history: list[float] = field(default_factory=list)


def panel_rest(
    vertices: NDArray[np.float64],
    faces: NDArray[np.int64],
    length_directions: NDArray[np.float64],
    girth_scale: NDArray[np.float64] | float,
    length_scale: NDArray[np.float64] | float,
) -> NDArray[np.float64]:
    """Each triangle flattened in its own plane, (F, 3, 2): x across the
    segment (scaled by `girth_scale`), y along it (`length_scale`). Scales are
    per face or scalars; `length_directions` (m, 3) per vertex."""
    corners = vertices[faces]  # (F, 3, 3)
    first = corners[:, 1] - corners[:, 0]
    normals = np.cross(first, corners[:, 2] - corners[:, 0])
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-20)
    along = length_directions[faces].mean(axis=1)
    along -= np.einsum("fc,fc->f", along, normals)[:, None] * normals
    weak = np.linalg.norm(along, axis=1) < 1e-6
    along[weak] = first[weak]
    along /= np.linalg.norm(along, axis=1, keepdims=True)
    across = np.cross(along, normals)
    offsets = corners - corners[:, :1]
    x = np.einsum("fkc,fc->fk", offsets, across) * np.asarray(girth_scale).reshape(-1, 1)
    y = np.einsum("fkc,fc->fk", offsets, along) * np.asarray(length_scale).reshape(-1, 1)
    panel: NDArray[np.float64] = np.stack([x, y], axis=-1)
    return panel


def simulator() -> tuple[Any, Any, Any]:
    """warp, newton and newton's Style3D cloth module, imported quietly;
    an ImportError saying how to install them where they are missing."""
    try:
        import warp as wp

        # Keep warp's greeting and per-module load lines out of the logs.
        wp.config.log_level = wp.LOG_WARNING
        import newton
        from newton.solvers import style3d
    except ImportError as error:
        raise ImportError(
            "draping needs the simulator: pip install 'sizer[sim]' (newton, scipy)"
        ) from error
    return wp, newton, style3d


class Fabric(Protocol):
    """The settings a cloth scene needs (both generators' settings have them)."""

    @property
    def density(self) -> float: ...
    @property
    def stretch(self) -> tuple[float, float, float]: ...
    @property
    def bending(self) -> float: ...
    @property
    def particle_radius(self) -> float: ...
    @property
    def contact_ke(self) -> float: ...
    @property
    def contact_kd(self) -> float: ...
    @property
    def friction(self) -> float: ...
    @property
    def contact_margin(self) -> float: ...
    @property
    def iterations(self) -> int: ...
    @property
    def linear_iterations(self) -> int: ...


@dataclass
class ClothScene:
    """A Style3D cloth over a static mesh collider, ready to step.

    Attributes:
        model, solver: newton's; states `current` and `following` swap
        each step.
    """

    model: Any
    solver: Any
    current: Any
    following: Any
    control: Any
    pipeline: Any
    contacts: Any

    def step(self, dt: float) -> None:
        self.pipeline.collide(self.current, self.contacts)
        self.solver.step(self.current, self.following, self.control, self.contacts, dt)
        self.current, self.following = self.following, self.current

    def p99_speed(self) -> float:
        return float(np.percentile(np.linalg.norm(self.current.particle_qd.numpy(), axis=1), 99))


def cloth_scene(
    collider_vertices: NDArray[np.float32],
    collider_faces: NDArray[np.int32],
    start: NDArray[Any],
    faces: NDArray[Any],
    panel: NDArray[np.float64],
    stiffness_scale: NDArray[np.float64] | None,
    fabric: Fabric,
    device: str = "cpu",
) -> ClothScene:
    """Build the cloth (`start` positions, `faces`, per-corner 2-D rest
    shape `panel` (F, 3, 2), stretch stiffness scaled per face) over a
    static collider, under gravity (-z), on `device`."""
    wp, newton, style3d = simulator()
    builder = newton.ModelBuilder(gravity=(0.0, 0.0, -9.81), up_axis=newton.Axis.Z)
    newton.solvers.SolverStyle3D.register_custom_attributes(builder)
    shape = builder.default_shape_cfg.copy()
    shape.ke, shape.kd, shape.mu = fabric.contact_ke, fabric.contact_kd, fabric.friction
    collider = newton.Mesh(
        np.ascontiguousarray(collider_vertices, np.float32),
        np.ascontiguousarray(collider_faces, np.int32).ravel(),
    )
    builder.add_shape_mesh(body=-1, mesh=collider, cfg=shape)
    base = np.array(fabric.stretch, dtype=np.float64)
    stretch: Any
    if stiffness_scale is None:
        stretch = wp.vec3(*base)
    else:
        stretch = [wp.vec3(*(base * s)) for s in np.asarray(stiffness_scale, dtype=np.float64)]
    style3d.add_cloth_mesh(
        builder,
        pos=wp.vec3(0.0, 0.0, 0.0),
        rot=wp.quat_identity(),
        vel=wp.vec3(0.0, 0.0, 0.0),
        vertices=np.asarray(start, dtype=np.float64).tolist(),
        indices=np.asarray(faces).ravel().tolist(),
        density=fabric.density,
        panel_verts=np.asarray(panel).reshape(-1, 2).tolist(),
        panel_indices=list(range(3 * len(faces))),
        tri_aniso_ke=stretch,
        edge_aniso_ke=wp.vec3(fabric.bending, fabric.bending, fabric.bending),
        particle_radius=fabric.particle_radius,
    )
    model = builder.finalize(device=device)
    model.soft_contact_ke = fabric.contact_ke
    model.soft_contact_kd = fabric.contact_kd
    model.soft_contact_mu = fabric.friction
    config = newton.solvers.SolverStyle3D.Config(
        iterations=fabric.iterations, linear_iterations=fabric.linear_iterations
    )
    solver = newton.solvers.SolverStyle3D(model=model, config=config)
    pipeline = newton.CollisionPipeline(model, soft_contact_gap=fabric.contact_margin)
    return ClothScene(
        model=model,
        solver=solver,
        current=model.state(),
        following=model.state(),
        control=model.control(),
        pipeline=pipeline,
        contacts=pipeline.contacts(),
    )


def drape(
    collider_vertices: NDArray[np.float32],
    collider_faces: NDArray[np.int32],
    start: NDArray[np.float32],
    faces: NDArray[np.int64],
    panel: NDArray[np.float64],
    stiffness_scale: NDArray[np.float64] | None = None,
    settings: DrapeSettings = FAST,
) -> DrapeResult:
    """Drop a garment (starting at `start`) onto a static collider under
    gravity (-z) and simulate until it settles or `settings.frames` pass.

    Args:
        collider_vertices, collider_faces: the body (and any garments under).
        start: (m, 3) initial garment vertices (just outside the collider).
        faces: (F, 3) garment triangles.
        panel: (F, 3, 2) rest shape of each triangle (see `panel_rest`).
        stiffness_scale: (F,) multiplies the stretch stiffness per triangle
            (an elastic waistband), or None.
    """
    started = time.perf_counter()
    scene = cloth_scene(
        collider_vertices, collider_faces, start, faces, panel, stiffness_scale, settings
    )
    history = []
    speed = float("inf")
    frame = 0
    for frame in range(1, settings.frames + 1):
        scene.step(settings.dt)
        if frame % 5 == 0 or frame == settings.frames:
            speed = scene.p99_speed()
            history.append(speed)
            if speed < settings.settle_speed and frame >= settings.frames // 3:
                break
    return DrapeResult(
        vertices=scene.current.particle_q.numpy().astype(np.float32),
        frames=frame,
        settled=speed < settings.settle_speed,
        p99_speed=speed,
        seconds=time.perf_counter() - started,
        history=history,
    )
