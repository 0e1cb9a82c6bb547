"""The networks of SIZER: pose and shape regressors, ParserNet, SizerNet."""

from sizer.models.features import farthest_points, size_one_hot, vertex_normals
from sizer.models.parser import ParserNet, ParserOutput
from sizer.models.poseshape import (
    PoseRegressor,
    ShapeRegressor,
    SmoothBody,
    regressed_smooth_body,
)
from sizer.models.pretrained import load_pretrained, pretrained_classes
from sizer.models.sizer_net import SizerNet

__all__ = [
    "ParserNet",
    "ParserOutput",
    "PoseRegressor",
    "ShapeRegressor",
    "SizerNet",
    "SmoothBody",
    "farthest_points",
    "load_pretrained",
    "pretrained_classes",
    "regressed_smooth_body",
    "size_one_hot",
    "vertex_normals",
]
