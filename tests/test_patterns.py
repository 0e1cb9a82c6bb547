"""Sewing patterns: drafting checks, triangulation, seams merged into one
oriented mesh, and the size table's grading."""

from __future__ import annotations

import itertools
from collections import Counter

import numpy as np
import pytest
import torch
from numpy.typing import NDArray

from sizer import body
from sizer.patterns import Edge, Panel, Pattern, Seam, sew, triangulate_panel
from sizer.patterns.placement import BodyPlacement, place
from sizer.patterns.programs import PROGRAMS, pattern
from sizer.patterns.sizes import SIZE_TABLES, garment_measurements
from sizer.sizes import SIZES


def flat(p: Pattern) -> dict:
    return {name: (lambda points: np.c_[points, np.zeros(len(points))]) for name in p.panels}


def rectangle(name: str, width: float, height: float) -> Panel:
    return Panel(
        name,
        (
            Edge.line("bottom", (0, 0), (width, 0)),
            Edge.line("right", (width, 0), (width, height)),
            Edge.line("top", (width, height), (0, height)),
            Edge.line("left", (0, height), (0, 0)),
        ),
    )


def placed_body(betas: list[float] | None = None) -> BodyPlacement:
    """The default body in its rest pose, with `betas` (or the mean shape)."""
    model = body.load("default")
    out = model() if betas is None else model(betas=torch.tensor([betas]))
    return BodyPlacement.of(
        out.vertices[0].numpy(),
        model.faces.numpy(),
        out.joints[0].numpy(),
        model.joint_names,
        model.region_labels.numpy(),
    )


def boundary_edges(faces: NDArray) -> tuple[Counter, Counter]:
    directed: Counter = Counter()
    for face in faces.tolist():
        for a, b in zip(face, face[1:] + face[:1], strict=True):
            directed[(a, b)] += 1
    undirected: Counter = Counter()
    for (a, b), count in directed.items():
        undirected[(min(a, b), max(a, b))] += count
    return directed, undirected


def test_edges_sample_evenly_and_measure_their_length() -> None:
    line = Edge.line("e", (0, 0), (0.3, 0.4))
    assert line.length == pytest.approx(0.5)
    samples = line.sample(5)
    np.testing.assert_allclose(np.linalg.norm(np.diff(samples, axis=0), axis=1), 0.1)
    # A quarter circle as a cubic Bézier (the usual 0.5523 handles).
    k = 0.5523
    arc = Edge.curve("arc", (1, 0), (1, k), (k, 1), (0, 1))
    assert arc.length == pytest.approx(np.pi / 2, 1e-3)
    steps = np.linalg.norm(np.diff(arc.sample(20), axis=0), axis=1)
    assert steps.max() / steps.min() < 1.02
    polyline = Edge.polyline("p", (0, 0), (1, 0), (1, 2))
    assert polyline.length == pytest.approx(3.0)
    mirrored = arc.mirrored()
    np.testing.assert_allclose(mirrored.start, (0, 1))
    np.testing.assert_allclose(mirrored.end, (-1, 0))


def test_panels_and_patterns_check_what_they_are_given() -> None:
    square = rectangle("r", 1, 1)
    clockwise = tuple(Edge(e.name, e.control[::-1]) for e in reversed(square.edges))
    with pytest.raises(ValueError, match="clockwise"):
        Panel("cw", clockwise)
    with pytest.raises(ValueError, match="ends at"):
        Panel("gap", (Edge.line("a", (0, 0), (1, 0)), Edge.line("b", (1, 0.1), (0, 0))))
    a, b = rectangle("a", 0.3, 0.2), rectangle("b", 0.3, 0.5)
    with pytest.raises(ValueError, match="differ by more than"):
        Pattern("x", {"a": a, "b": b}, (Seam("a", "right", "b", "left"),))
    with pytest.raises(ValueError, match="in two seams"):
        Pattern("x", {"a": a}, (Seam("a", "right", "a", "left"), Seam("a", "left", "a", "right")))
    with pytest.raises(ValueError, match="no edge"):
        Pattern("x", {"a": a}, (Seam("a", "right", "a", "nowhere"),))


def test_a_panel_triangulates_evenly_and_covers_its_area() -> None:
    arm = pattern("t-shirt", "M").panels["sleeve_left"]
    spacing = 0.015
    counts = {edge.name: max(1, round(edge.length / spacing)) for edge in arm.edges}
    mesh = triangulate_panel(arm, counts, spacing)
    corners = mesh.points[mesh.faces]
    u, w = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
    signed = 0.5 * (u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0])
    assert (signed > 0).all()  # counter-clockwise, no slivers flipped
    outline = mesh.points[: sum(counts.values())]
    x, y = outline[:, 0], outline[:, 1]
    polygon_area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    assert signed.sum() == pytest.approx(polygon_area, rel=1e-9)
    lengths = np.linalg.norm(np.concatenate([u, w, corners[:, 2] - corners[:, 1]]), axis=1)
    assert spacing * 0.4 < np.median(lengths) < spacing * 1.3
    assert lengths.max() < 2.2 * spacing
    for name, indices in mesh.edge_points.items():
        assert len(indices) == counts[name] + 1


@pytest.mark.parametrize("garment_class", sorted(PROGRAMS))
@pytest.mark.parametrize("size", SIZES)
def test_programs_sew_into_one_oriented_mesh(garment_class: str, size: str) -> None:
    p = pattern(garment_class, size)
    mesh = sew(p, flat(p), spacing=0.02)
    directed, undirected = boundary_edges(mesh.faces)
    assert max(directed.values()) == 1  # consistently oriented: seams run opposite ways
    assert set(undirected.values()) <= {1, 2}  # manifold
    border = {edge for edge, count in undirected.items() if count == 1}
    opening_edges = set()
    for loop in mesh.openings.values():
        opening_edges |= {(min(a, b), max(a, b)) for a, b in itertools.pairwise(loop)}
    assert border == opening_edges  # every free edge is an opening, nothing else is open
    assert mesh.rest_area == pytest.approx(p.area, rel=0.01)
    assert np.isin(np.arange(len(mesh.vertices)), mesh.faces).all()


def test_the_size_table_grades_every_pattern() -> None:
    tee = {size: pattern("t-shirt", size) for size in SIZES}
    # Front and back together span the garment's chest girth.
    chest = [
        np.ptp(tee[s].panels["front"].outline()[:, 0])
        + np.ptp(tee[s].panels["back"].outline()[:, 0])
        for s in SIZES
    ]
    np.testing.assert_allclose(chest, [0.96, 1.04, 1.12, 1.20], atol=1e-9)
    areas = [tee[s].area for s in SIZES]
    assert areas == sorted(areas)
    trousers = [pattern("pants", s).area for s in SIZES]
    assert trousers == sorted(trousers)
    for table in SIZE_TABLES.values():
        assert set(table.grade) <= set(table.base)
    with pytest.raises(ValueError, match="size"):
        pattern("t-shirt", "XXL")
    with pytest.raises(ValueError, match="no garment program"):
        pattern("kilt", "M")


def test_placement_starts_seams_close_and_wraps_the_body() -> None:
    placement = placed_body()
    for garment_class in PROGRAMS:
        p = pattern(garment_class, "M")
        mesh = sew(p, place(p, placement), spacing=0.02)
        assert mesh.seam_gap.max() < 0.11, (garment_class, mesh.seam_gap)
        # Outward: face normals point away from the nearest bone under the
        # panel (a sleeve's upper arm; else the torso's or a leg's axis).
        corners = mesh.vertices[mesh.faces]
        normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
        centroid = corners.mean(axis=1)
        j = placement.joints
        trunk = [("pelvis", "neck")] + [(f"{s}_hip", f"{s}_ankle") for s in ("left", "right")]
        closest = np.zeros_like(centroid)
        for index, name in enumerate(mesh.panel_names):
            side = name.removeprefix("sleeve_")
            bones = [(f"{side}_shoulder", f"{side}_elbow")] if name.startswith("sleeve") else trunk
            faces = mesh.face_panels == index
            nearest = []
            for a, b in bones:
                ab = j[b] - j[a]
                t = np.clip((centroid[faces] - j[a]) @ ab / (ab @ ab), 0, 1)
                nearest.append(j[a] + t[:, None] * ab)
            stacked = np.stack(nearest)  # (bones, f, 3)
            pick = np.argmin(np.linalg.norm(stacked - centroid[faces], axis=2), axis=0)
            closest[faces] = stacked[pick, np.arange(faces.sum())]
        outward = np.einsum("fc,fc->f", normals, centroid - closest) > 0
        assert outward.mean() > 0.95, (garment_class, outward.mean())  # a flipped panel: < 0.1


# The shape of the `full` preset's subject s002: its ears reach out as far
# as the middle of a vest's shoulder seam.
WIDE_HEAD_BETAS = [
    -1.26, 1.51, 1.35, 0.78, 0.26, -0.31, 1.46, 1.96, 1.8, 1.32,
    0.36, -1.21, -0.0, 0.66, -1.29, 0.4, 0.43, 0.7, -1.18, -0.66,
]  # fmt: skip


@pytest.mark.parametrize("betas", [None, WIDE_HEAD_BETAS], ids=["default", "wide-head"])
def test_tops_start_with_their_armholes_below_the_shoulders(betas: list[float] | None) -> None:
    placement = placed_body(betas)
    shoulder = placement.joints["left_shoulder"] @ placement.up
    tops = [name for name in PROGRAMS if "armhole_depth" in garment_measurements(name, "M")]
    for garment_class, size in itertools.product(tops, SIZES):
        p = pattern(garment_class, size)
        m = p.meta
        front = place(p, placement)["front"]
        underarm = front(np.array([[m["chest"] / 4, m["length"] - m["armhole_depth"]]]))[0]
        middle = ((m["neck_width"] + m["shoulder"]) / 4, m["length"] - m["shoulder_drop"] / 2)
        seam = front(np.array([middle]))[0]
        # The armhole's bottom under the shoulder joint, the shoulder seam
        # on the shoulder (CLEARANCE above it), not up by the head.
        assert -0.13 < underarm @ placement.up - shoulder < -0.03, (garment_class, size)
        assert 0.05 < seam @ placement.up - shoulder < 0.13, (garment_class, size)


def test_designs_change_the_size_table_as_documented() -> None:
    from sizer.patterns.design import Design, draw

    def chest(p: Pattern) -> float:
        return sum(np.ptp(p.panels[name].outline()[:, 0]) for name in ("front", "back"))

    slim, regular, loose = (
        pattern("polo", "M", Design(fit=f)) for f in ("slim", "regular", "loose")
    )
    assert chest(slim) == pytest.approx(chest(regular) - 0.04)
    assert chest(loose) == pytest.approx(chest(regular) + 0.06)
    # A design keeps the grade: slim L is regular L less the same 4 cm.
    assert chest(pattern("polo", "L", Design(fit="slim"))) == pytest.approx(chest(slim) + 0.08)
    longer = pattern("coat", "M", Design(length=3.0))
    height = np.ptp(longer.panels["back"].outline()[:, 1])
    assert height == pytest.approx(
        np.ptp(pattern("coat", "M").panels["back"].outline()[:, 1]) + 0.03
    )
    flared = pattern("skirt", "M", Design(flare=1.5)).meta
    table = SIZE_TABLES["skirt"].at("M")
    assert flared["hem"] == pytest.approx(table["hip"] + 1.5 * (table["hem"] - table["hip"]))
    with pytest.raises(ValueError, match="fit"):
        Design(fit="baggy")
    # Every drawn design still drafts, sews and closes (seams within 4 %).
    rng = np.random.default_rng(0)
    for garment_class in PROGRAMS:
        for _ in range(3):
            design = draw(garment_class, rng)
            for size in ("S", "XL"):
                p = pattern(garment_class, size, design)
                mesh = sew(p, flat(p), spacing=0.03)
                _, undirected = boundary_edges(mesh.faces)
                assert set(undirected.values()) <= {1, 2}


def test_cloth_is_drawn_within_its_kind() -> None:
    from sizer.data.synth.fabric import FABRICS, draw_cloth, with_cloth
    from sizer.data.synth.sewing import SEWING
    from sizer.garments import GARMENT_CLASSES

    assert set(FABRICS) == set(GARMENT_CLASSES)
    rng = np.random.default_rng(1)
    for garment_class, fabric in FABRICS.items():
        for _ in range(20):
            cloth = draw_cloth(garment_class, rng)
            assert fabric.stretch[0] <= cloth.stretch <= fabric.stretch[1]
            assert fabric.bending[0] * 0.99 <= cloth.bending <= fabric.bending[1] * 1.01
            assert fabric.density[0] <= cloth.density <= fabric.density[1]
    knit, woven = FABRICS["t-shirt"], FABRICS["shirt"]
    assert knit.kind == "knit" and woven.kind == "woven"  # noqa: PT018
    assert knit.stretch[1] < woven.stretch[0]  # knits give more
    settings = with_cloth(SEWING, draw_cloth("coat", rng))
    assert settings.density >= 0.3
    assert settings.stretch[2] == pytest.approx(0.3 * settings.stretch[0])


def boundary_loops(faces: NDArray) -> int:
    """How many closed boundary loops a mesh has (its openings)."""
    directed, undirected = boundary_edges(faces)
    border = [edge for edge, count in directed.items() if undirected[tuple(sorted(edge))] == 1]
    following = dict(border)
    loops, seen = 0, set()
    for start in following:
        if start in seen:
            continue
        loops += 1
        vertex = start
        while vertex not in seen:
            seen.add(vertex)
            vertex = following[vertex]
    return loops


@pytest.mark.parametrize(
    ("garment_class", "openings"),
    [
        ("t-shirt", 4),  # hem, neck, two sleeve ends
        ("polo", 4),  # the neck runs over the collar, its open front and the placket
        ("shirt", 4),
        ("dress-shirt", 4),
        ("hoodie", 4),  # hem, the hood's face, two cuffs
        ("vest", 4),  # hem, neck, two armholes
        ("coat", 4),
        ("pants", 3),  # waist, two hems
        ("shorts", 3),
        ("skirt", 2),  # waist, hem
    ],
)
def test_each_class_has_the_openings_of_its_kind(garment_class: str, openings: int) -> None:
    p = pattern(garment_class, "M")
    mesh = sew(p, flat(p), spacing=0.02)
    assert boundary_loops(mesh.faces) == openings
    # Parts sewn into a class are where the class has them.
    parts = {
        "polo": {"collar", "placket"},
        "shirt": {"collar", "cuff_left", "cuff_right"},
        "hoodie": {"hood_left", "hood_right", "cuff_left", "cuff_right"},
        "skirt": {"band_front", "band_back"},
    }
    assert parts.get(garment_class, set()) <= set(p.panels)
    if garment_class == "vest":
        assert not any(name.startswith("sleeve") for name in p.panels)
