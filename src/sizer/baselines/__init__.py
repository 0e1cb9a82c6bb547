"""The paper's baselines: linear parsing (Table 1) and resizing (Table 2)."""

from sizer.baselines.parsing import LassoParser
from sizer.baselines.resizing import LinearScaling, average_prediction, error_margin

__all__ = ["LassoParser", "LinearScaling", "average_prediction", "error_margin"]
