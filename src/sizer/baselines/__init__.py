"""The paper's baselines: linear and FC parsing (Table 1), resizing (Table 2)."""

from sizer.baselines.parsing import LassoParser
from sizer.baselines.resizing import LinearScaling, average_prediction, error_margin
from sizer.models.fc import FCParser

__all__ = ["FCParser", "LassoParser", "LinearScaling", "average_prediction", "error_margin"]
