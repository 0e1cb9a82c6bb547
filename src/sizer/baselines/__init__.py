"""The paper's baselines: resizing (Table 2)."""

from sizer.baselines.resizing import LinearScaling, average_prediction, error_margin

__all__ = ["LinearScaling", "average_prediction", "error_margin"]
