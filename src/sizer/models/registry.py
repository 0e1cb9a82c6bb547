"""Every network of the package, built from what names it: the task it was
trained for ("poseshape", "parser", "sizer"), its garment class ("body"
for the body network) and its keyword options (`arch`, `hidden`, ...).

This is the one place a network is made from a config, for a fresh
training run, a checkpoint and a shipped weights file alike, so that the
three cannot drift apart; it needs nothing from `sizer.training`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import torch
from torch import nn

from sizer.body import BodyModel
from sizer.garments import template
from sizer.garments.template import body_fingerprint
from sizer.models.body_parser import BODY, BodyParserNet
from sizer.models.fc import FCParser
from sizer.models.parser import ParserNet
from sizer.models.poseshape import PoseShapeNet
from sizer.models.sizer_net import SizerNet

__all__ = ["NETWORK_TASKS", "build_network", "learned_names", "load_network"]

NETWORK_TASKS = ("poseshape", "parser", "sizer")


def build_network(
    task: str, garment_class: str, options: Mapping[str, Any], body: BodyModel
) -> nn.Module:
    """A fresh network of `task` for `garment_class` on `body`:
    PoseShapeNet (poseshape), ParserNet or, with `arch="fc"`, the FC
    baseline (parser; "body" gives BodyParserNet), SizerNet (sizer)."""
    if task not in NETWORK_TASKS:
        raise ValueError(f"task: expected one of {NETWORK_TASKS}, got {task!r}")
    settings = dict(options)
    if task == "poseshape":
        return PoseShapeNet(body, **settings)
    if not garment_class:
        raise ValueError(f"task {task!r} needs a garment class")
    if task == "sizer":
        return SizerNet(body, template(garment_class, body), **settings)
    if garment_class == BODY:
        if settings.get("arch") == "fc":
            raise ValueError("the FC baseline parses garments, not the body")
        return BodyParserNet(body, **settings)
    garment = template(garment_class, body)
    if settings.get("arch") == "fc":
        settings.pop("arch")
        return FCParser(body, garment, **settings)
    return ParserNet(body, garment, **settings)


def learned_names(network: nn.Module) -> set[str]:
    """The state a training run changes: every parameter, and the buffers
    a module lists in `learned_buffers` (ParserNet's `mix`). The rest
    (neighbourhoods, cut-out priors, frames) is rebuilt from the template."""
    names = {name for name, _ in network.named_parameters()}
    for prefix, module in network.named_modules():
        for buffer in getattr(module, "learned_buffers", ()):
            names.add(f"{prefix}.{buffer}" if prefix else buffer)
    return names


def load_network(
    config: Mapping[str, Any],
    identity: Mapping[str, Any],
    state: Mapping[str, torch.Tensor],
    body: BodyModel,
    source: str,
    learned_only: bool = False,
) -> nn.Module:
    """The network a config names (`task`, `garment_class`, `model`), on
    `body`, with `state` loaded, in eval mode.

    Args:
        identity: what it was trained for; its `body_model` fingerprint
            must be `body`'s.
        state: a state dict; with `learned_only`, only the learned part
            (what shipped weights hold) and the rest comes from the build.
        source: named in every error (a file path).
    """
    trained_on = identity.get("body_model")
    if trained_on != body_fingerprint(body):
        raise ValueError(
            f"{source}: trained on body model {trained_on!r}, "
            f"not on this one ({body_fingerprint(body)!r})"
        )
    network = build_network(
        config["task"], config.get("garment_class", ""), config.get("model", {}), body
    )
    if learned_only:
        result = network.load_state_dict(dict(state), strict=False)
        rebuilt = {name for name, _ in network.named_buffers()} - learned_names(network)
        missing = [name for name in result.missing_keys if name not in rebuilt]
        if missing or result.unexpected_keys:
            raise ValueError(
                f"{source}: parameters do not fit the {config['task']} network "
                f"(missing {missing}, unexpected {result.unexpected_keys})"
            )
    else:
        network.load_state_dict(dict(state))
    network.eval()
    return network
