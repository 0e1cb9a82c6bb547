"""Training: configs and presets, the tasks (pose/shape, ParserNet,
SizerNet), checkpoints, the shared loop and the export to shipped weights (see `training/` for the
scripts)."""

from sizer.training.checkpoint import load_checkpoint, load_model, save_checkpoint
from sizer.training.config import TASKS, TrainConfig, load_config
from sizer.training.export import export_weights, typical_fits
from sizer.training.loop import EpochMetrics, TrainResult, train
from sizer.training.tasks import StepResult, Task, make_task

__all__ = [
    "TASKS",
    "EpochMetrics",
    "StepResult",
    "Task",
    "TrainConfig",
    "TrainResult",
    "export_weights",
    "load_checkpoint",
    "load_config",
    "load_model",
    "make_task",
    "save_checkpoint",
    "train",
    "typical_fits",
]
