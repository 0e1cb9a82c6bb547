"""The networks: shapes, the convex weights, the starting points (cut-out,
smooth body, identity resize) and that a few steps of training lower the
paper's losses."""

from __future__ import annotations

import dataclasses

import pytest
import torch

from sizer import body, garments, losses
from sizer.geometry.differentiable import torch_vertex_normals
from sizer.models import (
    BodyParserNet,
    ParserNet,
    PoseRegressor,
    ShapeRegressor,
    SizerNet,
    farthest_points,
    size_one_hot,
)


@pytest.fixture(scope="module")
def model() -> body.BodyModel:
    return body.load("default")


@pytest.fixture(scope="module")
def posed(model: body.BodyModel) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    generator = torch.Generator().manual_seed(0)
    betas = model.sample_betas(2, seed=3)
    pose = 0.05 * torch.randn(2, model.num_joints, 3, generator=generator)
    return betas, pose, model(betas, pose).vertices


def cutout(template: garments.GarmentTemplate, mesh: torch.Tensor) -> torch.Tensor:
    weights = template.body_weights.to(mesh.dtype)
    return torch.stack([weights @ item for item in mesh])


@pytest.mark.parametrize(("arch", "hidden"), [("local", 64), ("dense", 8)])
def test_parser_starts_at_the_cutout(
    model: body.BodyModel, posed: tuple[torch.Tensor, ...], arch: str, hidden: int
) -> None:
    template = garments.template("t-shirt", model)
    net = ParserNet(model, template, arch=arch, hidden=hidden)  # type: ignore[arg-type]
    registration = posed[2]
    out = net(registration)
    assert out.vertices.shape == (2, template.num_vertices, 3)
    assert out.weights.shape == (2, template.num_vertices, 50)
    assert out.vertices.dtype == out.weights.dtype == torch.float32
    assert bool((out.weights >= 0).all())
    torch.testing.assert_close(out.weights.sum(-1), torch.ones(2, template.num_vertices))
    # W = I^g: the network reproduces the cut-out body_weights · M.
    torch.testing.assert_close(out.vertices, cutout(template, registration), atol=2e-6, rtol=0)
    # ... and it is G = W M over the neighbourhoods, by a naive gather.
    naive = (out.weights[..., None] * registration[:, net.neighbours]).sum(dim=2)
    torch.testing.assert_close(out.vertices, naive, atol=1e-6, rtol=1e-5)
    out.vertices.square().sum().backward()
    assert all(p.grad is not None for p in net.parameters() if p.requires_grad)


def test_body_parser_starts_at_the_skin_and_the_smooth_body(
    model: body.BodyModel, posed: tuple[torch.Tensor, ...]
) -> None:
    net = BodyParserNet(model, hidden=32)
    smooth = posed[2] + 0.01
    skin = torch.ones(posed[2].shape[:2], dtype=torch.bool)
    skin[0, 5000:] = False  # the first body is covered from vertex 5000 on
    out = net(posed[2], smooth_body=smooth, skin=skin)
    assert out.weights.shape == (2, model.num_vertices, 51)
    # The body's cut-out: the input on visible skin, the smooth body under cloth.
    expected = torch.where(skin[..., None], posed[2], smooth)
    torch.testing.assert_close(out.vertices, expected, atol=1e-6, rtol=0)
    with pytest.raises(ValueError, match="needs smooth_body"):
        net(posed[2])


def test_regressed_smooth_body_is_laid_on_the_skin(model: body.BodyModel) -> None:
    from sizer.models import regressed_smooth_body

    # Untrained regressors give the mean shape in the A-pose.
    pose_net, shape_net = PoseRegressor(model), ShapeRegressor(model)
    mean = model(shape_net.betas_mean[None], torch.zeros(1, model.num_joints, 3)).vertices
    shift = torch.tensor([0.1, -0.2, 0.05])
    registration = (mean + shift).repeat(2, 1, 1)
    skin = torch.ones(2, model.num_vertices, dtype=torch.bool)
    registration[1, 100:] += 0.5  # garbage where the second one is covered
    skin[1, 100:] = False
    with torch.no_grad():
        fit = regressed_smooth_body(model, pose_net, shape_net, registration, skin)
    torch.testing.assert_close(fit.trans, shift.expand(2, 3), atol=1e-5, rtol=0)
    torch.testing.assert_close(fit.vertices[0], registration[0], atol=1e-5, rtol=0)
    assert fit.pose.shape == (2, model.num_joints, 3)
    with pytest.raises(ValueError, match="skin: expected"):
        regressed_smooth_body(model, pose_net, shape_net, registration, skin[:, :-1])


@pytest.mark.parametrize("hold_covered", [True, False])
def test_body_parser_keeps_the_smooth_body_under_the_cloth(
    model: body.BodyModel, posed: tuple[torch.Tensor, ...], hold_covered: bool
) -> None:
    import numpy as np

    torch.manual_seed(0)
    net = BodyParserNet(model, hidden=32, readout_rank=0)
    net.mix.fill_(1.0)
    smooth = posed[2][:1].expand(2, -1, -1)
    covered = np.zeros(model.num_vertices, dtype=bool)
    covered[garments.template("t-shirt", model).covered_body_vertices] = True
    # The same input twice, 1 cm out along the normals where a t-shirt
    # covers: a t-shirt on the first body, bare skin (a fuller torso than
    # the smooth body's) on the second. Only `skin` tells them apart.
    normals = torch_vertex_normals(smooth, model.faces)
    registration = smooth + 0.01 * torch.from_numpy(covered)[None, :, None] * normals
    skin = torch.from_numpy(np.stack([~covered, np.ones_like(covered)]))  # (2, V)
    weights = torch.tensor(
        np.stack(
            [
                losses.skin_weights(model.template.numpy(), model.faces.numpy(), covered),
                np.ones(model.num_vertices),
            ]
        ),
        dtype=torch.float32,
    )
    optimiser = torch.optim.Adam(net.parameters(), lr=1e-2, eps=1e-15)
    for _ in range(40):
        optimiser.zero_grad()
        predicted = net(registration, smooth_body=smooth, skin=skin).vertices
        loss = losses.body_geodesic_l1(predicted, registration, weights)
        if hold_covered:
            loss = loss + losses.under_cloth_l1(predicted, smooth, weights)
        torch.autograd.backward(loss)
        optimiser.step()
    with torch.no_grad():
        predicted = net(registration, smooth_body=smooth, skin=skin).vertices
    deep = torch.from_numpy(weights[0].numpy() < 0.05)  # well under the t-shirt
    off_smooth = (predicted[0] - smooth[0]).norm(dim=-1)[deep].mean()
    # The bare torso keeps its detail either way.
    assert (predicted[1] - registration[1]).norm(dim=-1)[deep].mean() < 0.002
    if hold_covered:
        assert off_smooth < 0.002
    else:
        # Eq. 10 alone lets the covered body drift onto the cloth.
        assert off_smooth > 0.004
    with pytest.raises(ValueError, match="needs skin"):
        net(registration, smooth_body=smooth)


def test_parser_training_lowers_the_losses(
    model: body.BodyModel, posed: tuple[torch.Tensor, ...]
) -> None:
    template = garments.template("shorts", model)
    torch.manual_seed(0)
    net = ParserNet(model, template, hidden=32)
    registration = posed[2]
    # A garment W M can represent but the cut-out is not: each vertex at the
    # mean of its five geodesically nearest neighbours.
    target = registration[:, net.neighbours[:, :5]].mean(dim=2)
    faces = template.faces

    def terms() -> dict[str, torch.Tensor]:
        out = net(registration)
        return {
            "vertex": losses.vertex_l1(out.vertices, target),
            "normal": 0.1 * losses.normal_loss(out.vertices, target, faces),
            "laplacian": losses.laplacian_loss(out.vertices, target, faces),
            "weights": 0.1 * losses.weight_regularizer(out.weights, net.neighbours, registration),
        }

    # Past the schedule's ramp: W is the softmax branch, a blurred cut-out.
    net.mix.fill_(1.0)
    # At 1e-2 the run was chaotic: a vertex loss down to 0.34 of its start
    # on one thread, 0.88 on two, tripled on other bodies; 3e-3 gives
    # 0.22 on every body and thread count tried.
    optimiser = torch.optim.Adam(net.parameters(), lr=3e-3)
    before = {name: value.item() for name, value in terms().items()}
    for _ in range(30):
        optimiser.zero_grad()
        loss = sum(terms().values(), torch.zeros(()))
        torch.autograd.backward(loss)
        optimiser.step()
    after = {name: value.item() for name, value in terms().items()}
    assert after["vertex"] < 0.8 * before["vertex"]
    assert after["laplacian"] < 0.8 * before["laplacian"]
    assert all(after[name] < before[name] for name in before), (before, after)


def test_parser_residual_reaches_past_the_input(
    model: body.BodyModel, posed: tuple[torch.Tensor, ...]
) -> None:
    template = garments.template("shorts", model)
    registration = posed[2]
    start = cutout(template, registration)
    # Every vertex 3 cm out along the normals, where the convex hull of its
    # neighbourhood on the (mostly convex) leg does not reach.
    faces = torch.as_tensor(template.faces, dtype=torch.long)
    target = start + 0.03 * torch_vertex_normals(start, faces)
    errors = {}
    for residual in (False, True):
        torch.manual_seed(0)
        net = ParserNet(model, template, hidden=32, residual=residual)
        out = net(registration)
        # Untrained, the residual head adds nothing: the cut-out still.
        torch.testing.assert_close(out.vertices, start, atol=2e-6, rtol=0)
        assert (out.offsets is not None) == residual
        if out.offsets is not None:
            assert bool((out.offsets == 0).all())
            naive = (out.weights[..., None] * registration[:, net.neighbours]).sum(dim=2)
            torch.testing.assert_close(out.vertices - out.offsets, naive, atol=1e-6, rtol=1e-5)
        net.mix.fill_(1.0)
        optimiser = torch.optim.Adam(net.parameters(), lr=1e-2)
        for _ in range(20):
            optimiser.zero_grad()
            torch.autograd.backward(losses.vertex_l1(net(registration).vertices, target))
            optimiser.step()
        with torch.no_grad():
            out = net(registration)
        errors[residual] = (out.vertices - target).norm(dim=-1).mean().item()
        if out.offsets is not None:
            # G = W M + r, the offsets on top of a convex combination.
            naive = (out.weights[..., None] * registration[:, net.neighbours]).sum(dim=2)
            torch.testing.assert_close(out.vertices - out.offsets, naive, atol=1e-6, rtol=1e-5)
    assert errors[True] < 0.5 * errors[False], errors
    with pytest.raises(ValueError, match="residual"):
        ParserNet(model, template, arch="dense", hidden=8, residual=True)


def test_sizer_net_starts_at_identity_and_learns(
    model: body.BodyModel, posed: tuple[torch.Tensor, ...]
) -> None:
    betas, pose, _ = posed
    template = garments.template("t-shirt", model)
    torch.manual_seed(0)
    net = SizerNet(model, template, hidden=32)
    sizes_in, sizes_out = torch.tensor([0, 1]), torch.tensor([2, 3])
    garment = garments.garment_vertices(model, template, betas, pose)
    garment = garment + 0.003 * torch_vertex_normals(garment, torch.from_numpy(template.faces))
    resized = net(garment, betas, sizes_in, sizes_out, pose=pose)
    assert resized.shape == garment.shape
    torch.testing.assert_close(resized, garment, atol=2e-6, rtol=0)
    # A bigger size: 1 cm further out along the normals per size step.
    normals = torch_vertex_normals(garment, torch.from_numpy(template.faces))
    target = garment + 0.01 * (sizes_out - sizes_in).float()[:, None, None] * normals
    optimiser = torch.optim.Adam(net.parameters(), lr=3e-3)
    before = losses.vertex_l1(net(garment, betas, sizes_in, sizes_out, pose=pose), target).item()
    for _ in range(30):
        optimiser.zero_grad()
        loss = losses.vertex_l1(net(garment, betas, sizes_in, sizes_out, pose=pose), target)
        torch.autograd.backward(loss)
        optimiser.step()
    after = losses.vertex_l1(net(garment, betas, sizes_in, sizes_out, pose=pose), target).item()
    assert after < 0.5 * before
    with pytest.raises(ValueError, match=r"expected indices into \('S', 'M', 'L', 'XL'\)"):
        net(garment, betas, torch.tensor([0, 4]), sizes_out)


def test_sizer_net_size_prior_starts_at_the_mean_change(
    model: body.BodyModel, posed: tuple[torch.Tensor, ...]
) -> None:
    betas, pose, _ = posed
    template = garments.template("t-shirt", model)
    torch.manual_seed(0)
    net = SizerNet(model, template, hidden=32, size_prior=True)
    generator = torch.Generator().manual_seed(1)
    means = 0.01 * torch.randn(4, template.num_vertices, 3, generator=generator)
    net.set_size_means(means)
    offsets = 0.02 * torch.randn(2, template.num_vertices, 3, generator=generator)
    garment = garments.garment_vertices(model, template, betas, pose, garment_offsets=offsets)
    sizes_in, sizes_out = torch.tensor([0, 3]), torch.tensor([2, 1])
    # Untrained: the input's offsets plus the mean change from its size to the other.
    expected = garments.garment_vertices(
        model, template, betas, pose, garment_offsets=offsets + means[sizes_out] - means[sizes_in]
    )
    resized = net(garment, betas, sizes_in, sizes_out, pose=pose)
    torch.testing.assert_close(resized, expected, atol=2e-6, rtol=0)
    # Keeping none of the input's deviation gives the other size's mean.
    with torch.no_grad():
        net.kept_deviation.zero_()
    resized = net(garment, betas, sizes_in, sizes_out, pose=pose)
    mean_garment = garments.garment_vertices(
        model, template, betas, pose, garment_offsets=means[sizes_out]
    )
    torch.testing.assert_close(resized, mean_garment, atol=2e-6, rtol=0)
    # Set by training, so shipped: the registry's learned state holds them.
    from sizer.models.registry import learned_names

    assert {"size_means", "kept_deviation"} <= learned_names(net)
    assert "size_means" not in learned_names(SizerNet(model, template, hidden=32))
    with pytest.raises(ValueError, match=r"size means: expected \(4, "):
        net.set_size_means(means[:3])
    with pytest.raises(ValueError, match="without size_prior"):
        SizerNet(model, template, hidden=32).set_size_means(means)


def test_garment_offsets_invert_garment_vertices(
    model: body.BodyModel, posed: tuple[torch.Tensor, ...]
) -> None:
    betas, pose, _ = posed
    template = garments.template("pants", model)
    offsets = 0.02 * torch.randn(2, template.num_vertices, 3)
    trans = torch.tensor([[0.1, 0.0, -0.2], [0.0, 0.3, 0.0]])
    draped = garments.garment_vertices(model, template, betas, pose, trans, offsets)
    recovered = garments.garment_offsets(model, template, draped, betas, pose, trans)
    torch.testing.assert_close(recovered, offsets, atol=2e-6, rtol=0)


def test_pose_and_shape_regressors(model: body.BodyModel, posed: tuple[torch.Tensor, ...]) -> None:
    registration = posed[2]
    with torch.no_grad():
        pose = PoseRegressor(model, hidden=32)(registration)
        betas = ShapeRegressor(model, hidden=32)(registration)
    assert pose.shape == (2, model.num_joints, 3)
    assert betas.shape == (2, model.num_betas)
    # They start at the A-pose and the mean shape.
    assert float(pose.abs().max()) == 0.0
    torch.testing.assert_close(betas, torch.zeros_like(betas))
    # Translating the input changes nothing: coordinates are centred.
    shifted = PoseRegressor(model, hidden=32)
    torch.nn.init.normal_(shifted.layers[-1].weight)  # type: ignore[arg-type]
    torch.testing.assert_close(
        shifted(registration + 1.0), shifted(registration), atol=1e-4, rtol=0
    )


def test_features() -> None:
    points = torch.rand(200, 3).numpy()
    chosen = farthest_points(points, 20)
    assert len(set(chosen.tolist())) == 20
    assert chosen[0] == 0
    torch.testing.assert_close(
        size_one_hot(torch.tensor([0, 3])), torch.tensor([[1.0, 0, 0, 0], [0, 0, 0, 1.0]])
    )
    with pytest.raises(ValueError, match="integer indices"):
        size_one_hot(torch.tensor([0.5]))


def test_bad_input_names_both_sides(model: body.BodyModel) -> None:
    template = garments.template("t-shirt", model)
    net = ParserNet(model, template, hidden=16)
    with pytest.raises(
        ValueError, match=r"expected \(B, 13348, 3\) for this body model, got \(1, 6890, 3\)"
    ):
        net(torch.zeros(1, 6890, 3))
    with pytest.raises(ValueError, match="expected 'local' or 'dense'"):
        ParserNet(model, template, arch="wide")  # type: ignore[arg-type]
    other = dataclasses.replace(template, num_body_vertices=6890)
    with pytest.raises(ValueError, match="cut from a body with 6890 vertices; this body has 13348"):
        ParserNet(model, other)
    with pytest.raises(ValueError, match="cut from a body with 6890 vertices; this body has 13348"):
        SizerNet(model, other)
    with pytest.raises(ValueError, match="use a larger k"):
        ParserNet(model, template, k=1)
    with pytest.raises(ValueError, match=r"registration: expected \(B, 13348, 3\)"):
        PoseRegressor(model)(torch.zeros(2, 100, 3))


def test_every_parser_reads_one_input_type(model: body.BodyModel) -> None:
    """`parse(ParserInput)` is each parser's forward on the parts it needs."""
    from sizer.models import FCParser, ParserInput

    template = garments.template("t-shirt", model)
    betas = model.sample_betas(2, seed=1)
    pose = torch.zeros(2, model.num_joints, 3)
    with torch.no_grad():
        registration = model(betas, pose).vertices
        skin = torch.ones(2, model.num_vertices, dtype=torch.bool)
        inputs = ParserInput(registration, betas, pose, smooth_body=registration, skin=skin)
        garment_net = ParserNet(model, template, hidden=16)
        body_net = BodyParserNet(model, hidden=16)
        fc = FCParser(model, template, hidden=8)
        torch.testing.assert_close(garment_net.parse(inputs), garment_net(registration).vertices)
        torch.testing.assert_close(
            body_net.parse(inputs),
            body_net(registration, smooth_body=registration, skin=skin).vertices,
        )
        torch.testing.assert_close(fc.parse(inputs), fc(registration, betas, pose))
    with pytest.raises(ValueError, match="betas and pose"):
        fc.parse(ParserInput(registration))
