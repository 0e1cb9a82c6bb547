"""The weights shipped with the package: `load_pretrained(kind, class)`.

Each file in `sizer/models/weights/` is one trained network, written by
`sizer.training.export.export_weights` from a training run's checkpoint:
its resolved config, the identity it was trained for (task, class, body
model, architecture), its learned parameters only, stored in float16 (the
neighbourhoods, cut-out weights and template frames are rebuilt from the
template, which keeps the files small; float16 moves the t-shirt parser's
output by 0.002 mm on average, 0.05 mm at most, over its validation
split), the run's last validation metrics and its training time. SizerNet
files also hold the training split's mean offsets `D` per size (in the
template's rest frame), a typical garment of each size to start from when
only a body is known (`sizer recommend --betas`). `docs/models.md` is the
model card.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path
from typing import Any

import torch
from torch import nn

from sizer.body import BodyModel
from sizer.models.registry import load_network
from sizer.models.sizer_net import SizerNet

__all__ = [
    "FORMAT",
    "KINDS",
    "STORED",
    "Pretrained",
    "load_pretrained",
    "pretrained_classes",
    "read_pretrained",
]

KINDS = ("parser", "sizer", "pose", "shape")
FORMAT = 2
WEIGHTS = resources.files("sizer.models") / "weights"
STORED = torch.float16  # what the files hold; networks run in float32
# A directory of weights exported by `export_weights` (e.g. your own
# training runs), searched before the shipped ones.
WEIGHTS_ENV = "SIZER_WEIGHTS"


def _widen(tensors: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    return {name: value.float() for name, value in tensors.items()}


def _directories() -> list[Path]:
    found = [path for path in [Path(str(WEIGHTS))] if path.is_dir()]
    extra = os.environ.get(WEIGHTS_ENV)
    if extra:
        if not Path(extra).is_dir():
            raise ValueError(f"{WEIGHTS_ENV}={extra}: not a directory")
        found.insert(0, Path(extra))
    return found


def _file_name(kind: str, garment_class: str | None) -> str:
    if kind not in KINDS:
        raise ValueError(f"kind: expected one of {KINDS}, got {kind!r}")
    if kind in ("pose", "shape"):
        return "poseshape.pt"
    if not garment_class:
        raise ValueError(f"kind {kind!r} needs a garment class")
    return f"{kind}-{garment_class}.pt"


def pretrained_classes(kind: str) -> list[str]:
    """The garment classes (and "body" for the body parser) that have
    shipped weights of `kind` ("parser" or "sizer")."""
    if kind not in ("parser", "sizer"):
        raise ValueError(f"kind: expected 'parser' or 'sizer', got {kind!r}")
    prefix = f"{kind}-"
    return sorted(
        {
            entry.name.removeprefix(prefix).removesuffix(".pt")
            for directory in _directories()
            for entry in directory.iterdir()
            if entry.name.startswith(prefix) and entry.name.endswith(".pt")
        }
    )


class Pretrained:
    """The content of one shipped weights file (see the module docstring)."""

    def __init__(self, content: dict[str, Any], source: str) -> None:
        if content.get("format") != FORMAT:
            raise ValueError(f"{source}: not a sizer weights file of format {FORMAT}")
        self.source = source
        self.identity: dict[str, Any] = content["identity"]
        self.config: dict[str, Any] = content["config"]
        self.parameters: dict[str, torch.Tensor] = _widen(content["parameters"])
        self.metrics: list[dict[str, Any]] = content["metrics"]
        self.seconds: float = content["seconds"]
        self.extras: dict[str, torch.Tensor] = _widen(content["extras"])

    def build(self, body: BodyModel) -> nn.Module:
        """The network on `body` (which must be the body model it was
        trained on), in eval mode."""
        network = load_network(
            self.config, self.identity, self.parameters, body, self.source, learned_only=True
        )
        if isinstance(network, SizerNet):
            network.typical = dict(self.extras)
        return network


def read_pretrained(path: str | os.PathLike[str]) -> Pretrained:
    """Read a weights file (shipped or exported by `export_weights`)."""
    source = Path(path)
    if not source.is_file():
        raise ValueError(f"{source}: no weights file there")
    try:
        content = torch.load(source, map_location="cpu", weights_only=True)
    except Exception as error:  # torch raises several unrelated types for bad files
        raise ValueError(f"{source}: unreadable weights file ({error})") from None
    return Pretrained(content, str(source))


def load_pretrained(
    kind: str, garment_class: str | None = None, body: BodyModel | None = None
) -> nn.Module:
    """The shipped network of `kind` ("parser", "sizer", "pose", "shape")
    for `garment_class` (parser: a garment class or "body"; sizer: a
    garment class; pose, shape: none), on `body` (default: the embedded
    body model, the one they were trained on), in eval mode. A directory
    named by the environment variable SIZER_WEIGHTS is searched first.
    """
    from sizer import body as body_models

    name = _file_name(kind, garment_class)
    paths = [directory / name for directory in _directories() if (directory / name).is_file()]
    if not paths:
        known = pretrained_classes(kind) if kind in ("parser", "sizer") else []
        raise ValueError(
            f"no shipped {kind} weights for {garment_class!r}; shipped: {known or 'none'}"
        )
    model = body if body is not None else body_models.default_body()
    network = read_pretrained(paths[0]).build(model)
    if kind in ("pose", "shape"):
        part: nn.Module = getattr(network, kind)
        return part
    return network
