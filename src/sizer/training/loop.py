"""The training loop every script shares: Adam over the training split,
validation on the held-out split each epoch, CSV and TensorBoard logs, an
atomic checkpoint per epoch, exact resumption, and data-parallel training
under `torchrun` (gloo on CPU, nccl on GPU)."""

from __future__ import annotations

import csv
import logging
import math
import os
import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import torch
from torch import nn
from torch.utils.data import DataLoader, Subset

from sizer._atomic import remove_stale, replacing
from sizer.training.checkpoint import (
    load_checkpoint,
    random_state,
    restore_random_state,
    save_checkpoint,
)
from sizer.training.config import TrainConfig
from sizer.training.tasks import Task, TaskItems, make_task

__all__ = ["EpochMetrics", "TrainResult", "train"]

logger = logging.getLogger(__name__)

CHECKPOINT = "checkpoint.pt"
METRICS = "metrics.csv"
# Adam's epsilon, far below the smallest gradients we train on (the loss
# terms are in metres, about 1e-3, and a rarely hit garment vertex's own
# parameters get little of them), so every parameter's step stays about
# lr; the shipped weights were trained with it.
ADAM_EPS = 1e-15


@dataclass(frozen=True)
class EpochMetrics:
    """One row of `metrics.csv`: `loss` is the mean batch loss, `v_err_mm`
    the mean per-sample vertex error in millimetres, `terms` each weighted
    loss term's mean."""

    epoch: int
    split: str
    loss: float
    v_err_mm: float
    terms: dict[str, float]


@dataclass
class TrainResult:
    """Attributes: the trained network (unwrapped), every epoch's metrics
    (of this run and, after `resume`, the earlier ones) and the directory."""

    model: nn.Module
    metrics: list[EpochMetrics]
    out: Path


@dataclass(frozen=True)
class _Distributed:
    rank: int
    world: int
    device: torch.device


def _setup(config: TrainConfig) -> _Distributed:
    wants_cuda = config.device == "cuda" or (config.device == "auto" and torch.cuda.is_available())
    if config.device == "cuda" and not torch.cuda.is_available():
        raise ValueError("device: cuda asked for, but torch sees no CUDA device")
    world = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    if world > 1 and not torch.distributed.is_initialized():
        torch.distributed.init_process_group("nccl" if wants_cuda else "gloo")
    if wants_cuda:
        local = int(os.environ.get("LOCAL_RANK", "0"))
        torch.cuda.set_device(local)
        return _Distributed(rank, world, torch.device("cuda", local))
    return _Distributed(rank, world, torch.device("cpu"))


class _Board:
    """TensorBoard scalars (torch's SummaryWriter is untyped)."""

    def __init__(self, directory: Path) -> None:
        try:
            from torch.utils.tensorboard import SummaryWriter
        except ImportError as error:  # torch's module imports tensorboard
            raise ImportError(
                "training logs need tensorboard: pip install 'sizer[train]'"
            ) from error

        self._writer = SummaryWriter(str(directory))  # type: ignore[no-untyped-call]

    def scalars(self, rows: list[EpochMetrics]) -> None:
        for row in rows:
            values = {"loss": row.loss, "v_err_mm": row.v_err_mm, **row.terms}
            for name, value in values.items():
                self._writer.add_scalar(f"{row.split}/{name}", value, row.epoch)  # type: ignore[no-untyped-call]
        self._writer.flush()  # type: ignore[no-untyped-call]

    def close(self) -> None:
        self._writer.close()  # type: ignore[no-untyped-call]


def _to(batch: dict[str, torch.Tensor], device: torch.device) -> dict[str, torch.Tensor]:
    return {key: value.to(device) for key, value in batch.items()}


def _epoch_order(length: int, seed: int, epoch: int, env: _Distributed) -> list[int]:
    """This rank's share of a fixed per-epoch shuffle (the same on every
    rank and after a resume); every rank gets as many samples."""
    generator = torch.Generator().manual_seed(seed * 100_003 + epoch)
    order = torch.randperm(length, generator=generator).tolist()
    usable = length - length % env.world
    return order[env.rank : usable : env.world]


def _reduce(values: dict[str, float], env: _Distributed) -> dict[str, float]:
    if env.world == 1:
        return values
    keys = sorted(values)
    tensor = torch.tensor([values[k] for k in keys], dtype=torch.float64, device=env.device)
    torch.distributed.all_reduce(tensor)
    return dict(zip(keys, tensor.tolist(), strict=True))


def _run_epoch(
    task: Task,
    model: nn.Module,
    data: TaskItems,
    indices: list[int],
    config: TrainConfig,
    env: _Distributed,
    optimiser: torch.optim.Optimizer | None,
    description: str,
    first_step: int = 0,
    total_steps: int = 1,
) -> dict[str, float]:
    """Sums over the batches of this rank: loss, terms, errors, counts.
    Training batches are steps `first_step`, `first_step + 1`, ... of
    `total_steps`."""
    from tqdm import tqdm

    per_rank = max(1, config.batch_size // env.world)
    loader = DataLoader(
        Subset(data, indices), batch_size=per_rank, num_workers=config.loader_workers
    )
    sums: dict[str, float] = defaultdict(float)
    model.train(optimiser is not None)
    bar = tqdm(loader, desc=description, unit="batch", disable=env.rank != 0, leave=False)
    for index, batch in enumerate(bar):
        batch = _to(batch, env.device)
        if optimiser is not None:
            task.before_step(model, first_step + index)
            for group in optimiser.param_groups:
                group["lr"] = _learning_rate(config, first_step + index, total_steps)
        with torch.set_grad_enabled(optimiser is not None):
            result = task.step(model, batch)
        if optimiser is not None:
            optimiser.zero_grad()
            torch.autograd.backward(result.loss)
            optimiser.step()
        loss = result.loss.item()
        sums["loss"] += loss
        sums["batches"] += 1
        sums["error"] += result.vertex_error
        sums["count"] += result.count
        for name, value in result.terms.items():
            sums[f"term/{name}"] += value
        bar.set_postfix(loss=f"{loss:.4g}")
    return _reduce(dict(sums), env)


def _learning_rate(config: TrainConfig, step: int, total_steps: int) -> float:
    if config.lr_schedule == "cosine":
        return config.lr * 0.5 * (1.0 + math.cos(math.pi * step / max(total_steps, 1)))
    return config.lr


def _metrics(epoch: int, split: str, sums: dict[str, float]) -> EpochMetrics:
    batches = max(sums.get("batches", 0.0), 1.0)
    return EpochMetrics(
        epoch=epoch,
        split=split,
        loss=sums.get("loss", 0.0) / batches,
        v_err_mm=1000.0 * sums.get("error", 0.0) / max(sums.get("count", 0.0), 1.0),
        terms={
            key.removeprefix("term/"): value / batches
            for key, value in sorted(sums.items())
            if key.startswith("term/")
        },
    )


def _write_metrics(path: Path, rows: list[EpochMetrics]) -> None:
    terms = sorted({name for row in rows for name in row.terms})
    with replacing(path) as temporary, open(temporary, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["epoch", "split", "loss", "v_err_mm", *terms])
        for row in rows:
            writer.writerow(
                [row.epoch, row.split, f"{row.loss:.6g}", f"{row.v_err_mm:.4f}"]
                + [f"{row.terms.get(name, 0.0):.6g}" for name in terms]
            )


def train(config: TrainConfig, resume: bool = False) -> TrainResult:
    """Train `config.task` for `config.epochs` epochs into `config.out`.

    With `resume`, continue from `OUT/checkpoint.pt` (its task, class, body
    model and architecture must match this config's) to the same result an
    uninterrupted run gives. Under `torchrun`, each of the WORLD_SIZE
    processes trains on its share of every batch (`batch_size` is the
    global batch) and rank 0 writes the logs and checkpoints.
    """
    from sizer import body as body_models

    env = _setup(config)
    torch.manual_seed(config.seed)
    # Its own copy, not the shared default_body(): it moves to the device.
    body = body_models.load("default").to(env.device)
    task = make_task(config, body)
    network = task.build_model().to(env.device)
    optimiser = torch.optim.Adam(network.parameters(), lr=config.lr, eps=ADAM_EPS)
    out = Path(config.out)
    out.mkdir(parents=True, exist_ok=True)
    remove_stale(out)  # a killed run's half-written checkpoint
    history: list[EpochMetrics] = []
    start = 0
    # Wall time of the epochs so far, across resumes (for model cards).
    seconds = 0.0
    if resume and (out / CHECKPOINT).is_file():
        state = load_checkpoint(out / CHECKPOINT, task.identity)
        network.load_state_dict(state["model"])
        optimiser.load_state_dict(state["optimiser"])
        restore_random_state(state["random"])
        history = [EpochMetrics(**row) for row in state["metrics"]]
        start = state["epoch"] + 1
        seconds = state.get("seconds", 0.0)
        logger.info("resuming %s at epoch %d", out, start)
    model: nn.Module = network
    if env.world > 1:
        model = nn.parallel.DistributedDataParallel(
            network, device_ids=[env.device.index] if env.device.type == "cuda" else None
        )
    train_set, test_set = task.dataset("train"), task.dataset("test")
    if len(train_set) < env.world:
        raise ValueError(f"{config.data}: {len(train_set)} training samples for {env.world} ranks")
    board = _Board(out / "tensorboard") if env.rank == 0 else None
    test_indices = list(range(env.rank, len(test_set), env.world))
    for epoch in range(start, config.epochs):
        started = time.perf_counter()
        order = _epoch_order(len(train_set), config.seed, epoch, env)
        steps = math.ceil(len(order) / max(1, config.batch_size // env.world))
        sums = _run_epoch(
            task,
            model,
            train_set,
            order,
            config,
            env,
            optimiser,
            f"epoch {epoch} train",
            first_step=epoch * steps,
            total_steps=config.epochs * steps,
        )
        rows = [_metrics(epoch, "train", sums)]
        with torch.no_grad():
            sums = _run_epoch(
                task, model, test_set, test_indices, config, env, None, f"epoch {epoch} test"
            )
        rows.append(_metrics(epoch, "test", sums))
        history += rows
        seconds += time.perf_counter() - started
        if board is not None:
            for row in rows:
                logger.info(
                    "epoch %d %s: loss %.5g, v_err %.2f mm",
                    row.epoch,
                    row.split,
                    row.loss,
                    row.v_err_mm,
                )
            board.scalars(rows)
            _write_metrics(out / METRICS, history)
            save_checkpoint(
                out / CHECKPOINT,
                {
                    "identity": task.identity,
                    "config": config.to_dict(),
                    "model": network.state_dict(),
                    "optimiser": optimiser.state_dict(),
                    "epoch": epoch,
                    "random": random_state(),
                    "metrics": [row.__dict__ for row in history],
                    "seconds": seconds,
                },
            )
    if board is not None:
        board.close()
    return TrainResult(network, history, out)
