"""Size and speed of every network on this machine's CPU (issue 5 targets):
parameter counts, training throughput (forward, backward and an Adam step
on a batch of 8, samples per second) and SizerNet's inference time per
garment. Inputs are the default body in sampled shapes and small poses,
so no dataset is needed.

    python benches/models.py [--garment t-shirt] [--repeats 5]
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import torch
from torch import nn

from sizer import body, garments, losses
from sizer.models import ParserNet, PoseRegressor, ShapeRegressor, SizerNet


def median_seconds(run: Callable[[], object], repeats: int) -> float:
    run()  # warm-up: allocations, lazy initialisation
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        run()
        times.append(time.perf_counter() - started)
    return statistics.median(times)


def parameters(network: nn.Module) -> int:
    return sum(p.numel() for p in network.parameters())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--garment", default="t-shirt")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--batch", type=int, default=8)
    args = parser.parse_args()
    torch.manual_seed(0)
    model = body.load("default")
    shirt = garments.template(args.garment, model)
    betas = model.sample_betas(args.batch, seed=0)
    pose = 0.03 * torch.randn(args.batch, model.num_joints, 3)
    with torch.no_grad():
        registration = model(betas, pose).vertices
        garment = garments.garment_vertices(model, shirt, betas, pose)
    sizes_in = torch.ones(args.batch, dtype=torch.long)
    sizes_out = torch.full((args.batch,), 3)

    def trainer(network: nn.Module, loss: Callable[[], torch.Tensor]) -> Callable[[], None]:
        optimiser = torch.optim.Adam(network.parameters(), lr=1e-4)

        def step() -> None:
            optimiser.zero_grad()
            torch.autograd.backward(loss())
            optimiser.step()

        return step

    rows = []
    local = ParserNet(model, shirt)
    dense = ParserNet(model, shirt, arch="dense", hidden=256)
    for parser_net in (local, dense):
        parser_net.mix.fill_(1.0)  # past the schedule's ramp, as for most of training
    sizer_net = SizerNet(model, shirt)
    pose_net, shape_net = PoseRegressor(model), ShapeRegressor(model)
    cases: list[tuple[str, nn.Module, Callable[[], torch.Tensor]]] = [
        (
            "ParserNet local",
            local,
            lambda: losses.vertex_l1(local(registration).vertices, garment),
        ),
        (
            "ParserNet dense (hidden 256)",
            dense,
            lambda: losses.vertex_l1(dense(registration).vertices, garment),
        ),
        (
            "SizerNet",
            sizer_net,
            lambda: losses.vertex_l1(sizer_net(garment, betas, sizes_in, sizes_out, pose), garment),
        ),
        (
            "PoseRegressor",
            pose_net,
            lambda: losses.pose_loss(model, pose_net(registration), pose, betas, registration),
        ),
        (
            "ShapeRegressor",
            shape_net,
            lambda: losses.shape_loss(model, shape_net(registration), betas, pose, registration),
        ),
    ]
    for name, network, loss in cases:
        seconds = median_seconds(trainer(network, loss), args.repeats)
        rows.append((name, parameters(network), args.batch / seconds))
    with torch.no_grad():
        one = (garment[:1], betas[:1], sizes_in[:1], sizes_out[:1], pose[:1])
        inference = median_seconds(lambda: sizer_net(*one), 4 * args.repeats)
    print(
        f"{args.garment}: m = {shirt.num_vertices}, V = {model.num_vertices}, K = 50, "
        f"batch {args.batch}, {torch.get_num_threads()} threads\n"
    )
    print("| model | parameters | training samples/s |")
    print("|---|---:|---:|")
    for name, count, throughput in rows:
        print(f"| {name} | {count:,} | {throughput:.1f} |")
    print(f"\nlocal / dense parameters: {100 * rows[0][1] / rows[1][1]:.2f} %")
    print(f"SizerNet inference, one garment: {1000 * inference:.1f} ms")


if __name__ == "__main__":
    main()
