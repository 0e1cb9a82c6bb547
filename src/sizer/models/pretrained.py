"""The weights shipped with the package: `load_pretrained(kind, class)`.

Each file in `sizer/models/weights/` is one trained network, written by
`export_weights` from a training run's checkpoint: its resolved config, the
identity it was trained for (task, class, body model, architecture), its
learned parameters only, stored in float16 (the neighbourhoods, cut-out
weights and template frames are rebuilt from the template, which keeps the
files small; float16 moves the t-shirt parser's output by 0.002 mm on
average, 0.05 mm at most, over its validation split), the
run's last validation metrics and its training time. SizerNet files also
hold the training split's mean offsets `D` per size (in the template's rest
frame), a typical garment of each size to start from when only a body is
known (`sizer recommend --betas`). `docs/models.md` is the model card.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path
from typing import Any

import torch
from torch import nn

from sizer.body import BodyModel
from sizer.models.sizer_net import SizerNet

__all__ = [
    "KINDS",
    "Pretrained",
    "export_weights",
    "load_pretrained",
    "pretrained_classes",
    "read_pretrained",
    "typical_fits",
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
        from sizer.garments.template import body_fingerprint
        from sizer.training.config import TrainConfig
        from sizer.training.tasks import make_task

        trained_on = self.identity["body_model"]
        if trained_on != body_fingerprint(body):
            raise ValueError(
                f"{self.source}: trained on body model {trained_on!r}, "
                f"not on this one ({body_fingerprint(body)!r})"
            )
        network = make_task(TrainConfig(**self.config), body).build_model()
        result = network.load_state_dict(self.parameters, strict=False)
        rebuilt = {name for name, _ in network.named_buffers()} - _learned_names(network)
        missing = [name for name in result.missing_keys if name not in rebuilt]
        if missing or result.unexpected_keys:
            raise ValueError(
                f"{self.source}: parameters do not fit the {self.config['task']} network "
                f"(missing {missing}, unexpected {result.unexpected_keys})"
            )
        if isinstance(network, SizerNet):
            network.typical = dict(self.extras)
        network.eval()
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
    model = body if body is not None else body_models.load("default")
    network = read_pretrained(paths[0]).build(model)
    if kind in ("pose", "shape"):
        part: nn.Module = getattr(network, kind)
        return part
    return network


def _learned_names(network: nn.Module) -> set[str]:
    """The state a training run changes: every parameter, and the buffers
    a module lists in `learned_buffers` (ParserNet's `mix`)."""
    names = {name for name, _ in network.named_parameters()}
    for prefix, module in network.named_modules():
        for buffer in getattr(module, "learned_buffers", ()):
            names.add(f"{prefix}.{buffer}" if prefix else buffer)
    return names


def export_weights(
    checkpoint: str | os.PathLike[str],
    out: str | os.PathLike[str],
    extras: dict[str, torch.Tensor] | None = None,
) -> Path:
    """Write the shipped form of a training run's checkpoint to `out`:
    parameters only (float16), no optimiser or random state, and the data
    and output paths of the machine it was trained on blanked."""
    from sizer.training.checkpoint import load_checkpoint

    content = load_checkpoint(checkpoint)
    network_state: dict[str, torch.Tensor] = content["model"]
    config = dict(content["config"], data="", out="")
    identity = content["identity"]
    # Only what training changes travels; the rest (neighbourhoods, cut-out
    # priors, frames) is rebuilt from the template.
    from sizer import body as body_models
    from sizer.training.config import TrainConfig
    from sizer.training.tasks import make_task

    fresh = make_task(TrainConfig(**config), body_models.load("default")).build_model()
    names = _learned_names(fresh)
    parameters = {
        name: value.detach().to(STORED).clone()
        for name, value in network_state.items()
        if name in names
    }
    history = content.get("metrics", [])
    last_epoch = max((row["epoch"] for row in history), default=-1)
    shipped = {
        "format": FORMAT,
        "identity": identity,
        "config": config,
        "parameters": parameters,
        "metrics": [row for row in history if row["epoch"] == last_epoch],
        "seconds": float(content.get("seconds", 0.0)),
        "extras": {name: value.to(STORED) for name, value in (extras or {}).items()},
    }
    target = Path(out)
    target.parent.mkdir(parents=True, exist_ok=True)
    torch.save(shipped, target)
    return target


def typical_fits(
    data: str | os.PathLike[str], garment_class: str, body: BodyModel
) -> dict[str, torch.Tensor]:
    """What `recommend` needs from the training split of `data` for one
    class: "mean_offsets" (4, m, 3), the mean offsets `D` of each size in
    the template's rest frame (zero for a size with no samples), and
    "mean_gap_mm" (4,), each size's mean garment-to-body gap (NaN where
    none)."""
    from sizer import metrics
    from sizer.data import SizerDataset
    from sizer.garments import garment_frame, template
    from sizer.sizes import SIZES

    tpl = template(garment_class, body)
    samples = SizerDataset(data, split="train", garment_class=garment_class)
    if not len(samples):
        raise ValueError(f"{data}: no training samples of {garment_class!r}")
    offsets = torch.zeros(len(SIZES), tpl.num_vertices, 3, dtype=torch.float64)
    gaps: list[list[float]] = [[] for _ in SIZES]
    faces = body.faces.numpy()
    for index in range(len(samples)):
        item = samples[index]
        size = SIZES.index(item["sizes"][garment_class])
        betas, pose, trans = item["betas"][None], item["pose"][None], item["trans"][None]
        garment = item["garments"][garment_class][None]
        with torch.no_grad():
            frame = garment_frame(body, tpl, betas, pose, trans, garment)
            offsets[size] += frame.unpose(garment)[0].double()
            smooth = body(betas, pose, trans=trans).vertices[0]
        gaps[size].append(float(metrics.mean_gap(garment[0].numpy(), smooth.numpy(), faces)))
    counts = torch.tensor([max(len(g), 1) for g in gaps], dtype=torch.float64)
    return {
        "mean_offsets": (offsets / counts[:, None, None]).float(),
        "mean_gap_mm": torch.tensor(
            [sum(g) / len(g) if g else float("nan") for g in gaps], dtype=torch.float32
        ),
    }
