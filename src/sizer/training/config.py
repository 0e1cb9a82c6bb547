"""Training configuration: one frozen dataclass, read from TOML presets and
command-line overrides, saved resolved in every checkpoint."""

from __future__ import annotations

import dataclasses
import os
import sys
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["PRESETS", "TASKS", "TrainConfig", "load_config", "preset_path"]

TASKS = ("poseshape", "parser", "sizer")
LR_SCHEDULES = ("constant", "cosine")


@dataclass(frozen=True)
class TrainConfig:
    """Attributes:
    task: "poseshape" (f^θ and f^β), "parser" (ParserNet for
        `garment_class`, or the body network for "body") or "sizer".
    garment_class: the garment (parser, sizer), "body" for f^B.
    data, out: dataset and output directories.
    epochs, batch_size, lr: Adam on the training split (paper: 8, 1e-4).
    lr_schedule: "constant" (the paper's) or "cosine" (from `lr` down to 0
        over the run's steps).
    seed: model initialisation and the order of batches.
    device: "auto" (CUDA when available), "cpu" or "cuda".
    loader_workers: DataLoader worker processes.
    model: keyword arguments of the network (e.g. `arch`, `hidden`).
    weights: loss weights by term (eqs. 4-5, 8-9; the paper gives none).
    max_samples: use only the first N training samples (0: all), for
        smoke runs.
    regressors: the body network's smooth body: "" for the reference β, θ;
        a poseshape run's checkpoint, or "pretrained" for the shipped
        regressors, for their prediction (what it gets in the pipeline).
    warmup_steps, ramp_steps: ParserNet's schedule from its cut-out: Adam
        steps supervising the softmax branch alone, then steps blending it
        linearly into `W` (`sizer.models.parser`).
    """

    task: str
    data: str
    out: str
    garment_class: str = ""
    epochs: int = 10
    batch_size: int = 8
    lr: float = 1e-4
    lr_schedule: str = "constant"
    seed: int = 0
    device: str = "auto"
    loader_workers: int = 0
    model: dict[str, Any] = field(default_factory=dict)
    weights: dict[str, float] = field(default_factory=dict)
    max_samples: int = 0
    regressors: str = ""
    warmup_steps: int = 25
    ramp_steps: int = 25

    def __post_init__(self) -> None:
        if self.task not in TASKS:
            raise ValueError(f"task: expected one of {TASKS}, got {self.task!r}")
        if self.task in ("parser", "sizer") and not self.garment_class:
            raise ValueError(f"task {self.task!r} needs a garment_class")
        for name in ("epochs", "batch_size"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name}: expected at least 1, got {getattr(self, name)}")
        for name in ("max_samples", "warmup_steps", "ramp_steps"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name}: expected 0 or more, got {getattr(self, name)}")
        if self.lr <= 0:
            raise ValueError(f"lr: expected a positive rate, got {self.lr}")
        if self.lr_schedule not in LR_SCHEDULES:
            raise ValueError(
                f"lr_schedule: expected one of {LR_SCHEDULES}, got {self.lr_schedule!r}"
            )
        if self.device not in ("auto", "cpu", "cuda"):
            raise ValueError(f"device: expected auto, cpu or cuda, got {self.device!r}")

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def load_config(preset: str | os.PathLike[str] | None = None, **overrides: Any) -> TrainConfig:
    """A config from a TOML file (its keys are `TrainConfig` fields; tables
    `model` and `weights` merge with the overrides) and keyword overrides
    (None values are ignored)."""
    values: dict[str, Any] = {}
    if preset is not None:
        path = Path(preset)
        if not path.is_file():
            raise ValueError(f"{path}: no such config file")
        try:
            values = tomllib.loads(path.read_text())
        except tomllib.TOMLDecodeError as error:
            raise ValueError(f"{path}: malformed TOML ({error})") from None
    known = {f.name for f in dataclasses.fields(TrainConfig)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ValueError(f"{preset}: unknown keys {unknown}; expected some of {sorted(known)}")
    for key, value in overrides.items():
        if value is None:
            continue
        if key in ("model", "weights"):
            values[key] = {**values.get(key, {}), **value}
        else:
            values[key] = value
    try:
        return TrainConfig(**values)
    except TypeError as error:
        raise ValueError(f"config: {error}") from None


PRESETS = resources.files("sizer.training") / "presets"


def preset_path(name: str) -> Path:
    """The shipped preset `name` (ValueError listing them when unknown)."""
    path = Path(str(PRESETS / f"{name}.toml"))
    if not path.is_file():
        known = sorted(
            p.name.removesuffix(".toml") for p in PRESETS.iterdir() if p.name.endswith(".toml")
        )
        raise ValueError(f"unknown preset {name!r}; expected one of {known}")
    return path
