"""The pieces of generator v2 around the simulation: pushing cloth clear
of a body, registering a drape into a template, what a garment covers,
and the simulation on a CUDA device where there is one."""

from __future__ import annotations

import numpy as np
import pytest

from sizer.data.synth.sewing import (
    Guide,
    SimulationFailedError,
    SimulationOverBudgetError,
    _guide,
    _Watch,
    push_out,
    step_out,
)
from sizer.data.synth.sewn import covered_by, register_to_template
from sizer.geometry import signed_distances, uv_sphere, vertex_normals


def test_push_out_clears_the_body_along_the_garment_normals() -> None:
    body_vertices, body_faces = uv_sphere(24, 32, 0.1)
    cloth_vertices, cloth_faces = uv_sphere(12, 16, 0.095)  # starts inside
    moved, count = push_out(
        cloth_vertices.astype(np.float64), cloth_faces, body_vertices, body_faces, 0.008
    )
    assert count == len(cloth_vertices)
    assert signed_distances(body_vertices, body_faces, moved).min() > 0.008 - 1e-3
    # Along the cloth's own normals: every vertex stays on its ray.
    normals = vertex_normals(cloth_vertices, cloth_faces)
    offset = moved - cloth_vertices
    along = np.einsum("vc,vc->v", offset, normals)
    np.testing.assert_allclose(np.linalg.norm(offset, axis=1), along, atol=1e-6)
    # An open surface only counts within its reach.
    far = cloth_vertices.astype(np.float64) * 3
    untouched, count = push_out(far, cloth_faces, body_vertices, body_faces, 0.008, reach=0.03)
    assert count == 0
    np.testing.assert_array_equal(untouched, far)


def test_push_out_with_overshoot_leaves_a_limb_by_its_nearest_side() -> None:
    # A limb along x (an ellipsoid 60 cm long and 6 cm thick) and a strip
    # of cloth across it, 1 cm inside its +y side, its normals along x.
    sphere, limb_faces = uv_sphere(48, 64, 1.0)
    limb = (sphere * np.array([0.3, 0.03, 0.03])).astype(np.float32)
    cloth = np.array([[0.0, 0.02, -0.01], [0.0, 0.02, 0.01], [0.0, 0.025, 0.0]])
    cloth_faces = np.array([[0, 1, 2]])
    along, _ = push_out(cloth, cloth_faces, limb, limb_faces, 0.008)
    assert np.abs(along[:, 0]).min() > 0.08  # 10-12 cm down the limb
    stepped, count = push_out(cloth, cloth_faces, limb, limb_faces, 0.008, overshoot=3.0)
    assert count == 3
    # Out of the +y side, a little over the depth: the naive reference is
    # the ellipsoid's nearest point, almost straight up in y.
    travelled = np.linalg.norm(stepped - cloth, axis=1)
    assert (travelled < 0.03).all(), travelled
    assert (stepped[:, 1] > 0.03).all()
    assert signed_distances(limb, limb_faces, stepped).min() > 0.006


def test_step_out_moves_what_is_inside_to_the_nearest_surface() -> None:
    radius = 0.1
    body_vertices, body_faces = uv_sphere(48, 64, radius)
    rng = np.random.default_rng(0)
    directions = rng.normal(size=(200, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    # Half of the points 0.5-3 cm inside the sphere, half outside it.
    depth = np.where(np.arange(200) < 100, rng.uniform(0.005, 0.03, 200), -0.01)
    points = directions * (radius - depth)[:, None]
    moved, behind = step_out(points, body_vertices, body_faces, 0.004)
    np.testing.assert_array_equal(behind, depth > 0)
    np.testing.assert_array_equal(moved[~behind], points[~behind])
    # Naive reference: a sphere's nearest point lies along the radius.
    reference = directions[behind] * (radius + 0.004)
    np.testing.assert_allclose(moved[behind], reference, atol=1.5e-3)  # the facets' sag
    travelled = np.linalg.norm(moved - points, axis=1)
    assert (travelled[behind] <= depth[behind] + 0.004 + 1.5e-3).all()
    assert signed_distances(body_vertices, body_faces, moved).min() > 0


def test_register_to_template_lands_on_the_drape() -> None:
    template_vertices, faces = uv_sphere(16, 24, 0.1)
    drape_vertices, drape_faces = uv_sphere(30, 40, 0.13)
    drape_vertices = drape_vertices * np.array([1.0, 1.0, 1.2], dtype=np.float32)
    registered, to_drape, from_drape = register_to_template(
        template_vertices.astype(np.float64), faces, drape_vertices.astype(np.float64), drape_faces
    )
    # On the drape (an ellipsoid x²/a² + y²/a² + z²/c² = 1), and covering it.
    a, c = 0.13, 0.156
    level = (registered[:, 0] ** 2 + registered[:, 1] ** 2) / a**2 + registered[:, 2] ** 2 / c**2
    np.testing.assert_allclose(level, 1.0, atol=0.03)
    assert to_drape < 0.002
    assert from_drape < 0.01
    # Smooth: neighbours keep their spacing up to the change of scale.
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]]])
    before = np.linalg.norm(template_vertices[edges[:, 0]] - template_vertices[edges[:, 1]], axis=1)
    after = np.linalg.norm(registered[edges[:, 0]] - registered[edges[:, 1]], axis=1)
    ratio = after / before  # the drape is 1.3 (around) to 1.56 (up) times the template
    assert ratio.max() / np.median(ratio) < 2.0  # no edge torn long


def tube(radius: float, height: float, rings: int, segments: int) -> tuple[np.ndarray, np.ndarray]:
    """An open cylinder round the z axis from z = 0 to `height`."""
    angle = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    z = np.linspace(0.0, height, rings)
    vertices = np.array(
        [[radius * np.cos(a), radius * np.sin(a), level] for level in z for a in angle]
    )
    faces = []
    for ring in range(rings - 1):
        for k in range(segments):
            a, b = ring * segments + k, ring * segments + (k + 1) % segments
            faces += [[a, b, b + segments], [a, b + segments, a + segments]]
    return vertices, np.array(faces, dtype=np.int64)


def test_register_to_template_reaches_a_longer_drape() -> None:
    # A sleeve 15 cm longer than its template: the template's cuff must
    # travel to the drape's, which closest points from the template alone
    # never ask for (each template vertex already lies over cloth). Each
    # fit moves the cuff part of the way, so a little stays uncovered.
    template_vertices, faces = tube(0.10, 0.30, 16, 32)
    drape_vertices, drape_faces = tube(0.12, 0.45, 40, 48)
    registered, _, from_drape = register_to_template(
        template_vertices, faces, drape_vertices, drape_faces
    )
    radius = np.hypot(registered[:, 0], registered[:, 1])
    np.testing.assert_allclose(radius, 0.12, atol=2e-3)
    cuff = np.arange(15 * 32, 16 * 32)  # the template's top ring
    assert registered[cuff, 2].min() > 0.43  # of 0.45; it had been at 0.30
    assert from_drape < 0.002
    # Every drape vertex has registered template near it (the short
    # template, as it was, leaves the top 15 cm uncovered).
    from sizer.geometry import closest_points

    reached = closest_points(registered, faces, drape_vertices).distances
    assert reached.max() < 0.02
    unmoved = closest_points(template_vertices, faces, drape_vertices).distances
    assert unmoved.max() > 0.14
    # The stretch spreads along the tube: no ring of edges takes it alone.
    rise = np.diff(registered[:, 2].reshape(16, 32).mean(axis=1))
    assert rise.max() < 2.5 * rise.mean()


def test_covered_by_takes_what_lies_under_the_cloth() -> None:
    body_vertices, body_faces = uv_sphere(24, 32, 0.1)
    shell_vertices, shell_faces = uv_sphere(24, 32, 0.13)
    lower_half = shell_faces[(shell_vertices[shell_faces][:, :, 2] < 0).all(axis=1)]
    everything = np.ones(len(body_vertices), dtype=bool)
    covered, landed = covered_by(
        body_vertices.astype(np.float64), body_faces, shell_vertices, lower_half, everything
    )
    assert covered[body_vertices[:, 2] < -0.02].all()
    assert not covered[body_vertices[:, 2] > 0.03].any()
    np.testing.assert_allclose(np.linalg.norm(landed[covered], axis=1), 0.13, atol=2e-3)
    nothing = np.zeros(len(body_vertices), dtype=bool)
    none, _ = covered_by(
        body_vertices.astype(np.float64), body_faces, shell_vertices, lower_half, nothing
    )
    assert not none.any()


def cuda_device() -> bool:
    try:
        import warp as wp

        return bool(wp.get_cuda_device_count())
    except ImportError:
        return False


class _Buffer:
    """What the simulation reads and writes of a warp array."""

    def __init__(self, values: np.ndarray) -> None:
        self.values = np.array(values, dtype=np.float32)

    def numpy(self) -> np.ndarray:
        return self.values.copy()

    def assign(self, values: np.ndarray) -> None:
        self.values = np.array(values, dtype=np.float32)

    def zero_(self) -> None:
        self.values[:] = 0.0


class _BlowingUpScene:
    """A stand-in for the cloth scene: each step moves every particle 1 mm
    down, and step `blows_up` (counting from 1) leaves NaN positions."""

    def __init__(self, particles: int, blows_up: int) -> None:
        self.model = type("Model", (), {"particle_mass": _Buffer(np.ones(particles))})()
        self.current = type(
            "State",
            (),
            {
                "particle_q": _Buffer(np.zeros((particles, 3))),
                "particle_qd": _Buffer(np.ones((particles, 3))),
            },
        )()
        self.steps, self.blows_up = 0, blows_up

    def step(self, dt: float) -> None:
        self.steps += 1
        positions = self.current.particle_q.values
        positions[:, 2] -= 0.001
        if self.steps == self.blows_up:
            positions[0] = np.nan


def test_a_guide_that_blows_up_is_undone_and_let_go() -> None:
    scene = _BlowingUpScene(particles=4, blows_up=3)
    guide = Guide(np.array([0, 1]), np.zeros(3), np.array([1.0, 0.0, 0.0]), np.pi / 2, steps=5)
    before = scene.current.particle_q.numpy()
    done = _guide(scene, np.ones(4, dtype=np.float32), guide, _Watch(60.0))
    assert done == 2
    assert scene.steps == 3
    positions = scene.current.particle_q.numpy()
    assert np.isfinite(positions).all()
    # The state the step that blew up started from: the free particles two
    # 1 mm steps down; the guided ones, on the axis, put back on it before
    # each step and moved by the second.
    np.testing.assert_allclose(positions[2:, 2], before[2:, 2] - 0.002, atol=1e-7)
    np.testing.assert_allclose(positions[:2], [[0.0, 0.0, -0.001]] * 2, atol=1e-7)
    # Let go: masses back, velocities zero.
    np.testing.assert_array_equal(scene.model.particle_mass.numpy(), 1.0)
    np.testing.assert_array_equal(scene.current.particle_qd.numpy(), 0.0)


def test_a_blow_up_or_overrun_elsewhere_is_a_failure() -> None:
    scene = _BlowingUpScene(particles=4, blows_up=2)
    watch = _Watch(60.0)
    watch.checked(scene, 0.01, "settling", 1)
    with pytest.raises(
        SimulationFailedError, match=r"non-finite positions in the settling phase \(step 2\)"
    ):
        watch.checked(scene, 0.01, "settling", 2)
    # A subclass: callers that only know failures still catch it.
    with pytest.raises(SimulationOverBudgetError, match="over the 0 s budget in the closing phase"):
        _Watch(0.0).checked(_BlowingUpScene(4, blows_up=0), 0.01, "closing", 1)


@pytest.mark.skipif(not cuda_device(), reason="needs a CUDA device for warp")
def test_the_drape_runs_on_cuda_like_on_the_cpu() -> None:
    import torch

    from sizer import body
    from sizer.data.synth import Outfit
    from sizer.data.synth.sewn import dress_sewn

    model = body.load()
    outfit = Outfit(
        "s", np.zeros(model.num_betas), np.zeros((model.num_joints, 3)), {"t-shirt": "M"}, 0
    )
    torch.set_num_threads(1)
    _, (cpu,) = dress_sewn(model, outfit, device="cpu")
    _, (gpu,) = dress_sewn(model, outfit, device="cuda")
    assert gpu.settled
    assert gpu.fit["ease"]["waist"] == pytest.approx(cpu.fit["ease"]["waist"], abs=2.0)
    assert gpu.area == pytest.approx(cpu.area, rel=0.03)


@pytest.fixture(scope="module")
def slim_adult() -> tuple:
    """The body model and the sampled adult with the smallest volume of 16."""
    pytest.importorskip("newton")
    import torch

    from sizer import body

    model = body.load()
    betas = model.sample_betas(16, seed=3)
    with torch.no_grad():
        vertices = model(betas=betas).vertices
    corners = vertices[:, model.faces]  # (B, F, 3, 3)
    volume = torch.einsum(
        "bfc,bfc->b", corners[:, :, 0], torch.linalg.cross(corners[:, :, 1], corners[:, :, 2])
    )
    return model, betas[int(torch.argmin(volume))].double().numpy()


# The tiny preset drapes the t-shirt and trousers; these are the others.
OTHER_CLASSES = ("polo", "shirt", "dress-shirt", "hoodie", "vest", "coat", "shorts", "skirt")


@pytest.mark.parametrize("garment_class", OTHER_CLASSES)
def test_every_class_sews_and_drapes_on_a_slim_adult(slim_adult: tuple, garment_class: str) -> None:
    import dataclasses

    from scipy.spatial import ConvexHull

    from sizer.body import measure
    from sizer.data.synth import Outfit
    from sizer.data.synth.sewing import SEWING
    from sizer.data.synth.sewn import dress_sewn
    from sizer.geometry import signed_distances

    model, betas = slim_adult
    coarse = dataclasses.replace(SEWING, spacing=0.03)  # a quarter of the vertices
    outfit = Outfit("s", betas, np.zeros((model.num_joints, 3)), {garment_class: "M"}, 0)
    arrays, (stats,) = dress_sewn(model, outfit, coarse)
    garment = arrays[f"raw/{garment_class}/vertices"].astype(np.float64)
    faces = arrays[f"raw/{garment_class}/faces"]
    import torch

    with torch.no_grad():  # the body it was draped on (A-pose, no personal details)
        out = model(betas=torch.tensor(betas[None], dtype=model.template.dtype))
    body_vertices = out.vertices[0].double().numpy()
    # At rest, or nearly: a hood or a skirt can still sway at the frame limit.
    assert stats.settled or stats.p99_speed < 0.05
    inside = signed_distances(body_vertices, model.faces.numpy(), garment) < -0.001
    assert inside.mean() < 0.005
    assert stats.p99_stretch < 1.35
    # On the body where the class is worn, looser than the skin there: the
    # convex hull of the garment's horizontal band around the landmark.
    m = measure(out.vertices[0], model.faces, out.joints[0], model.joint_names, model.region_labels)
    lower = garment_class in ("shorts", "skirt")
    height = m.landmarks.hip if lower else m.landmarks.chest
    up = m.landmarks.up
    # ±2 cm: at the coarse 3 cm spacing a ±1 cm band held as few as six
    # vertices of a loose dress shirt, whose hull fell short of the skin.
    band = np.abs(garment @ up - height) < 0.02
    torso = band & (np.abs((garment - out.joints[0][0].numpy()) @ m.landmarks.right) < 0.2)
    flat = garment[torso] - np.outer(garment[torso] @ up, up)
    basis = np.linalg.svd(flat - flat.mean(0))[2][:2]  # the horizontal plane
    perimeter = ConvexHull(
        (flat - flat.mean(0)) @ basis.T
    ).area  # a 2-D hull's "area" is its perimeter
    skin = (m.hip if lower else m.chest) / 100
    assert perimeter > skin
    assert len(faces) > 0
    assert stats.drape_to_registration < 0.03
    if garment_class == "hoodie":  # the hood is pushed back: none of it round the head
        neck = out.joints[0][model.joint_names.index("neck")].numpy()
        assert (garment @ up > neck @ up + 0.1).mean() < 0.01
