"""What each training script trains: the model, the items it reads from a
sizer dataset, its loss (the paper's eqs. 4-5 and 8-14) and its vertex
error. The loop in `loop.py` is the same for all three."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import torch
from torch import nn
from torch.utils.data import Dataset

from sizer import losses
from sizer.body import BodyModel
from sizer.data import SizePairs, SizerDataset
from sizer.garments import template, visible_skin
from sizer.garments.template import body_fingerprint
from sizer.models import (
    PoseRegressor,
    PoseShapeNet,
    ShapeRegressor,
    SizerNet,
    regressed_smooth_body,
)
from sizer.models.body_parser import BODY
from sizer.models.registry import build_network
from sizer.training.config import TrainConfig
from sizer.training.export import size_means

__all__ = [
    "PARSER_WEIGHTS",
    "POSESHAPE_WEIGHTS",
    "SIZER_WEIGHTS",
    "BodyParserTask",
    "FCParserTask",
    "GarmentParserTask",
    "ParserTask",
    "PoseShapeTask",
    "SizerTask",
    "StepResult",
    "Task",
    "make_task",
]

# Loss weights the paper does not give; chosen so each term starts within
# an order of magnitude of the vertex term on the tiny preset.
# "soft" supervises ParserNet's softmax branch alone (see sizer.models.parser);
# it fades out as the branch is blended into W, leaving eq. 8. "under" holds
# the body network's covered region to the smooth body (losses.under_cloth_l1);
# "truth" is eq. 9 on the body against the true body under the clothing,
# which only synthetic data has (the paper's scans do not: 0 by default).
PARSER_WEIGHTS = {
    "vertex": 1.0,
    "normal": 0.01,
    "laplacian": 1.0,
    "interp": 1.0,
    "w": 0.1,
    "soft": 1.0,
    "under": 1.0,
    "truth": 0.0,
}
SIZER_WEIGHTS = {"vertex": 1.0, "normal": 0.01, "laplacian": 1.0, "interp": 1.0}
POSESHAPE_WEIGHTS = {"pose": 1.0, "shape": 10.0, "vertex": 1.0}


@dataclass
class StepResult:
    """Attributes:
    loss: the weighted total (scalar tensor).
    terms: each weighted term's value.
    vertex_error: summed per-sample mean vertex error (m), and `count` the
        samples it sums, so errors average correctly across batches.
    """

    loss: torch.Tensor
    terms: dict[str, float]
    vertex_error: float
    count: int


class TaskItems(Dataset[dict[str, torch.Tensor]]):
    """A sizer dataset reduced to the tensors one task needs."""

    def __init__(self, source: Any, keys: Any, limit: int = 0) -> None:
        self.source, self.keys = source, keys
        self.length = min(len(source), limit) if limit else len(source)

    def __len__(self) -> int:
        return self.length

    def __getitem__(self, index: int) -> dict[str, torch.Tensor]:
        item: dict[str, torch.Tensor] = self.keys(self.source[index])
        return item


def _per_sample_error(predicted: torch.Tensor, target: torch.Tensor) -> float:
    return float((predicted - target).detach().norm(dim=-1).mean(dim=1).sum())


class Task:
    """Base: holds the config, the body model and the weights."""

    defaults: ClassVar[dict[str, float]] = {}

    def __init__(self, config: TrainConfig, body: BodyModel) -> None:
        self.config = config
        self.body = body
        unknown = sorted(set(config.weights) - set(self.defaults))
        if unknown:
            raise ValueError(
                f"weights: unknown terms {unknown} for task {config.task!r}; "
                f"expected some of {sorted(self.defaults)}"
            )
        self.weights = {**self.defaults, **config.weights}

    @property
    def identity(self) -> dict[str, Any]:
        return {
            "task": self.config.task,
            "garment_class": self.config.garment_class,
            "body_model": body_fingerprint(self.body),
            "model": dict(sorted(self.config.model.items())),
        }

    def build_model(self) -> nn.Module:
        """A fresh network for this config (`sizer.models.registry`)."""
        config = self.config
        return build_network(config.task, config.garment_class, config.model, self.body)

    def dataset(self, split: str) -> TaskItems:
        raise NotImplementedError

    def step(self, model: nn.Module, batch: dict[str, torch.Tensor]) -> StepResult:
        raise NotImplementedError

    def before_step(self, model: nn.Module, step: int) -> None:
        """Called before training step `step` (counted from 0 over the
        whole run, the same after a resume)."""

    def _limit(self, split: str) -> int:
        """`max_samples` caps the training split only; validation is whole."""
        return self.config.max_samples if split == "train" else 0

    def _check_vertices(self, dataset: Any, key: str, count: int, what: str) -> None:
        if len(dataset):
            found = dataset[0][key].shape[0]
            if found != count:
                raise ValueError(
                    f"{self.config.data}: its {key} has {found} vertices, {what} {count}"
                )


class PoseShapeTask(Task):
    """`f^θ` and `f^β` together, each against the other's reference value
    (eqs. 4-5; the paper trains them separately at first this way)."""

    defaults = POSESHAPE_WEIGHTS

    def dataset(self, split: str) -> TaskItems:
        source = SizerDataset(self.config.data, split=split)
        self._check_vertices(source, "registration", self.body.num_vertices, "the body model")
        keys = ("registration", "betas", "pose")
        return TaskItems(source, lambda item: {k: item[k] for k in keys}, self._limit(split))

    def step(self, model: nn.Module, batch: dict[str, torch.Tensor]) -> StepResult:
        registration, betas, pose = batch["registration"], batch["betas"], batch["pose"]
        predicted_pose, predicted_betas = model(registration)
        w = self.weights
        pose_term = losses.pose_loss(
            self.body, predicted_pose, pose, betas, registration, w["pose"], w["vertex"]
        )
        shape_term = losses.shape_loss(
            self.body, predicted_betas, betas, pose, registration, w["shape"], w["vertex"]
        )
        with torch.no_grad():
            predicted = self.body(predicted_betas, predicted_pose).vertices
            reference = self.body(betas, pose).vertices
        return StepResult(
            pose_term + shape_term,
            {"pose": pose_term.item(), "shape": shape_term.item()},
            _per_sample_error(predicted, reference),
            len(registration),
        )


class ParserTask(Task):
    """What the three parser tasks share: the reference registrations of a
    class's samples (or of every sample, for the body) and, for the two
    that predict `W`, ParserNet's `mix` schedule."""

    defaults = PARSER_WEIGHTS
    uses_mix: ClassVar[bool] = True

    def __init__(self, config: TrainConfig, body: BodyModel) -> None:
        super().__init__(config, body)
        if config.regressors:
            raise ValueError("regressors: only the body network uses a smooth body")
        self.template = template(config.garment_class, body)

    def before_step(self, model: nn.Module, step: int) -> None:
        if self.uses_mix:
            _module(model).mix.fill_(self.mix_at(step))

    def mix_at(self, step: int) -> float:
        """ParserNet's `mix` at training step `step`: 0 for the warm-up,
        then a linear ramp to 1."""
        ramped = step - self.config.warmup_steps
        if ramped < 0:
            return 0.0
        return min(1.0, (ramped + 1) / max(self.config.ramp_steps, 1))

    def _items(self, item: dict[str, Any]) -> dict[str, torch.Tensor]:
        out = {k: item[k] for k in ("registration", "body", "betas", "pose")}
        out["garment"] = item["garments"][self.config.garment_class]
        return out

    def _garment_class(self) -> str | None:
        return self.config.garment_class

    def dataset(self, split: str) -> TaskItems:
        source = SizerDataset(self.config.data, split=split, garment_class=self._garment_class())
        self._check_vertices(source, "registration", self.body.num_vertices, "the body model")
        return TaskItems(source, self._items, self._limit(split))

    def _garment_terms(
        self, predicted: torch.Tensor, batch: dict[str, torch.Tensor]
    ) -> dict[str, torch.Tensor]:
        """Eqs. 8 and 11-13 of a predicted garment against its reference."""
        target, faces = batch["garment"], self.template.faces
        return {
            "vertex": losses.vertex_l1(predicted, target),
            "normal": losses.normal_loss(predicted, target, faces),
            "laplacian": losses.laplacian_loss(predicted, target, faces),
            "interp": losses.interpenetration_loss(
                predicted, target, batch["body"], self.body.faces
            ),
        }


def _weighted(
    values: dict[str, torch.Tensor], scale: dict[str, float]
) -> tuple[torch.Tensor, dict[str, float]]:
    loss = sum((scale[name] * value for name, value in values.items()), torch.zeros(()))
    return loss, {name: (scale[name] * value).item() for name, value in values.items()}


class GarmentParserTask(ParserTask):
    """ParserNet for one garment class (eqs. 8-9, 11-14), its softmax
    branch supervised on its own while `mix` fades it in."""

    def step(self, model: nn.Module, batch: dict[str, torch.Tensor]) -> StepResult:
        registration, target = batch["registration"], batch["garment"]
        out = model(registration)
        network = _module(model)
        values = self._garment_terms(out.vertices, batch)
        values["w"] = losses.weight_regularizer(out.weights, network.neighbours, registration)
        values["soft"] = losses.vertex_l1(out.soft_vertices, target)
        scale = dict(self.weights)
        scale["soft"] = (1.0 - float(network.mix)) * self.weights["soft"]
        loss, terms = _weighted(values, scale)
        return StepResult(loss, terms, _per_sample_error(out.vertices, target), len(target))


class FCParserTask(ParserTask):
    """The FC baseline (`model.arch = "fc"`): `D^g` directly, no `W`, so
    no mix schedule and no weight terms."""

    uses_mix = False

    def step(self, model: nn.Module, batch: dict[str, torch.Tensor]) -> StepResult:
        target = batch["garment"]
        predicted = model(batch["registration"], batch["betas"], batch["pose"])
        loss, terms = _weighted(self._garment_terms(predicted, batch), dict(self.weights))
        return StepResult(loss, terms, _per_sample_error(predicted, target), len(target))


class BodyParserTask(ParserTask):
    """The body network `f^B` (eq. 10 against the clothed input and its
    complement against the smooth body). The smooth body is the
    regressors' prediction when `config.regressors` names them, as in the
    pipeline (paper Sec. 4.3), else the reference β, θ's."""

    def __init__(self, config: TrainConfig, body: BodyModel) -> None:
        Task.__init__(self, config, body)
        self._skin: dict[tuple[str, ...], tuple[torch.Tensor, torch.Tensor]] = {}
        self.regressors: tuple[PoseRegressor, ShapeRegressor] | None = None
        if config.regressors:
            self.regressors = _load_regressors(config.regressors, body)

    def _garment_class(self) -> str | None:
        return None  # every sample has a body under its clothes

    def _covered(self, classes: tuple[str, ...]) -> tuple[torch.Tensor, torch.Tensor]:
        """An outfit's skin weights `w_geo` (V,) and visible skin (V,) bool."""
        if classes not in self._skin:
            skin = visible_skin(classes, self.body)
            rest = self.body.template.detach().cpu().numpy()
            faces = self.body.faces.cpu().numpy()
            weights = losses.skin_weights(rest, faces, ~skin)
            self._skin[classes] = (
                torch.tensor(weights, dtype=torch.float32),
                torch.from_numpy(skin),
            )
        return self._skin[classes]

    def _items(self, item: dict[str, Any]) -> dict[str, torch.Tensor]:
        out = {k: item[k] for k in ("registration", "body", "betas", "pose")}
        out["skin_weights"], out["skin"] = self._covered(tuple(sorted(item["garment_classes"])))
        return out

    def step(self, model: nn.Module, batch: dict[str, torch.Tensor]) -> StepResult:
        registration = batch["registration"]
        w = self.weights
        with torch.no_grad():
            if self.regressors is None:
                smooth = self.body(batch["betas"], batch["pose"]).vertices
            else:
                pose_net, shape_net = self.regressors
                smooth = regressed_smooth_body(
                    self.body, pose_net, shape_net, registration, batch["skin"]
                ).vertices
        out = model(registration, smooth_body=smooth, skin=batch["skin"])
        fade = 1.0 - float(_module(model).mix)
        skin = batch["skin_weights"]

        def body_terms(vertices: torch.Tensor) -> dict[str, torch.Tensor]:
            return {
                "vertex": losses.body_geodesic_l1(vertices, registration, skin),
                "under": losses.under_cloth_l1(vertices, smooth, skin),
                "truth": losses.vertex_l1(vertices, batch["body"]),
            }

        values = body_terms(out.vertices)
        soft = sum(
            (w[name] * value for name, value in body_terms(out.soft_vertices).items()),
            torch.zeros(()),
        )
        values["w"] = losses.weight_regularizer(
            out.weights, _module(model).neighbours, torch.cat([registration, smooth], 1)
        )
        terms = {name: w[name] * value.item() for name, value in values.items()}
        terms["soft"] = fade * w["soft"] * soft.item()
        loss = sum((w[name] * value for name, value in values.items()), fade * w["soft"] * soft)
        error = _per_sample_error(out.vertices, batch["body"])
        return StepResult(loss, terms, error, len(registration))


def _load_regressors(source: str, body: BodyModel) -> tuple[PoseRegressor, ShapeRegressor]:
    """The frozen regressors of a poseshape run's checkpoint, or the shipped
    ones for "pretrained"."""
    from sizer.models.pretrained import load_pretrained
    from sizer.training.checkpoint import load_model

    if source == "pretrained":
        pose_net = load_pretrained("pose", body=body)
        shape_net = load_pretrained("shape", body=body)
    else:
        both = load_model(source, body)
        if not isinstance(both, PoseShapeNet):
            raise ValueError(f"regressors: {source} is not a poseshape run's checkpoint")
        pose_net, shape_net = both.pose, both.shape
    assert isinstance(pose_net, PoseRegressor)
    assert isinstance(shape_net, ShapeRegressor)
    device = body.template.device
    for network in (pose_net, shape_net):
        network.to(device).eval().requires_grad_(False)
    return pose_net, shape_net


class SizerTask(Task):
    """SizerNet on every (size_in, size_out) pair of one class (eq. 8
    without the weight term), the body for the interpenetration term being
    the smooth body of the pair's β, θ."""

    defaults = SIZER_WEIGHTS

    def __init__(self, config: TrainConfig, body: BodyModel) -> None:
        super().__init__(config, body)
        self.template = template(config.garment_class, body)

    def build_model(self) -> nn.Module:
        """A fresh SizerNet; with `size_prior`, its size means are the
        training split's (a size without samples takes the nearest size's)."""
        network = super().build_model()
        assert isinstance(network, SizerNet)
        if network.size_prior:
            network.set_size_means(size_means(self.config.data, self.template.name, self.body))
        return network

    def dataset(self, split: str) -> TaskItems:
        source = SizePairs(self.config.data, self.config.garment_class, split=split)
        self._check_vertices(
            source, "garment_in", self.template.num_vertices, f"the {self.template.name} template"
        )

        def keys(item: dict[str, Any]) -> dict[str, torch.Tensor]:
            out = {k: item[k] for k in ("garment_in", "garment_out", "betas", "pose", "trans")}
            out["size_in"] = torch.tensor(item["size_in"])
            out["size_out"] = torch.tensor(item["size_out"])
            return out

        return TaskItems(source, keys, self._limit(split))

    def step(self, model: nn.Module, batch: dict[str, torch.Tensor]) -> StepResult:
        betas, pose, trans = batch["betas"], batch["pose"], batch["trans"]
        target, faces = batch["garment_out"], self.template.faces
        predicted = model(
            batch["garment_in"], betas, batch["size_in"], batch["size_out"], pose, trans
        )
        with torch.no_grad():
            smooth = self.body(betas, pose, trans=trans).vertices
        values = {
            "vertex": losses.vertex_l1(predicted, target),
            "normal": losses.normal_loss(predicted, target, faces),
            "laplacian": losses.laplacian_loss(predicted, target, faces),
            "interp": losses.interpenetration_loss(predicted, target, smooth, self.body.faces),
        }
        w = self.weights
        loss = sum((w[name] * value for name, value in values.items()), torch.zeros(()))
        terms = {name: (w[name] * value).item() for name, value in values.items()}
        return StepResult(loss, terms, _per_sample_error(predicted, target), len(target))


def _module(model: nn.Module) -> Any:
    """The network inside a DistributedDataParallel wrapper (or itself)."""
    return model.module if isinstance(model, nn.parallel.DistributedDataParallel) else model


def make_task(config: TrainConfig, body: BodyModel) -> Task:
    """The task of `config`: one per network (the parser task is the
    garment ParserNet's, the FC baseline's or the body network's)."""
    if config.task == "parser":
        if config.garment_class == BODY:
            return BodyParserTask(config, body)
        if config.model.get("arch") == "fc":
            return FCParserTask(config, body)
        return GarmentParserTask(config, body)
    tasks: dict[str, type[Task]] = {"poseshape": PoseShapeTask, "sizer": SizerTask}
    return tasks[config.task](config, body)
