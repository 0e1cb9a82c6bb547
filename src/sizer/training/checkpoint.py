"""Checkpoints: the resolved config, the model, the optimiser, the epoch
and every random state, written atomically (a killed run never leaves a
broken checkpoint) and checked on load against the model they are for.

A checkpoint holds tensors and plain containers only, and is read with
`torch.load(weights_only=True)`: a crafted file cannot run code (pickle's
arbitrary globals are refused), so a run directory from someone else is as
safe to evaluate as a shipped weights file."""

from __future__ import annotations

import os
import random
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from sizer._atomic import replacing
from sizer.models.registry import load_network

__all__ = [
    "load_checkpoint",
    "load_model",
    "random_state",
    "restore_random_state",
    "save_checkpoint",
]


def random_state() -> dict[str, Any]:
    """Every global generator, the legacy numpy one included (code a run
    calls may draw from any of them, and a resumed run must continue each),
    as tensors and plain values so that `weights_only` loading reads it."""
    legacy: tuple[str, NDArray[np.uint32], int, int, float] = np.random.get_state()  # type: ignore[assignment]  # noqa: NPY002
    kind, keys, position, has_gauss, cached = legacy
    return {
        "python": random.getstate(),
        "numpy": (kind, torch.from_numpy(keys.astype(np.int64)), position, has_gauss, cached),
        "torch": torch.get_rng_state(),
        "cuda": torch.cuda.get_rng_state_all() if torch.cuda.is_available() else [],
    }


def restore_random_state(state: dict[str, Any]) -> None:
    random.setstate(state["python"])
    kind, keys, position, has_gauss, cached = state["numpy"]
    np.random.set_state(  # noqa: NPY002
        (kind, keys.numpy().astype(np.uint32), position, has_gauss, cached)
    )
    torch.set_rng_state(state["torch"])
    if state["cuda"] and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])


def save_checkpoint(path: str | os.PathLike[str], content: dict[str, Any]) -> None:
    """Write `content` to `path` through a temporary file and a rename."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    with replacing(target) as temporary:
        torch.save(content, temporary)


def load_checkpoint(
    path: str | os.PathLike[str], identity: dict[str, Any] | None = None
) -> dict[str, Any]:
    """Read a checkpoint. With `identity` (what the checkpoint must be for:
    task, garment class, body model, architecture), any difference is a
    ValueError naming both sides."""
    source = Path(path)
    if not source.is_file():
        raise ValueError(f"{source}: no checkpoint there")
    try:
        content: dict[str, Any] = torch.load(source, map_location="cpu", weights_only=True)
    except Exception as error:  # torch raises several unrelated types for bad files
        raise ValueError(
            f"{source}: unreadable checkpoint (a file that is not a sizer checkpoint, "
            f"or one holding objects other than tensors and plain values: {error})"
        ) from None
    if not isinstance(content, dict):
        raise ValueError(f"{source}: not a sizer checkpoint (holds a {type(content).__name__})")
    if identity is not None:
        found = content.get("identity", {})
        for key, wanted in identity.items():
            if found.get(key) != wanted:
                raise ValueError(
                    f"{source}: checkpoint is for {key} {found.get(key)!r}, "
                    f"but this run's {key} is {wanted!r}"
                )
    return content


def load_model(path: str | os.PathLike[str], body: Any) -> torch.nn.Module:
    """The trained network of a training run's checkpoint, rebuilt from its
    resolved config on `body` (which must be the body model it was trained
    on), in eval mode."""
    content = load_checkpoint(path)
    return load_network(
        content["config"], content.get("identity", {}), content["model"], body, str(path)
    )
