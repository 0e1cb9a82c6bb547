"""The networks of SIZER: pose and shape regressors, ParserNet, the FC
parsing baseline, SizerNet; the registry that builds and loads them, and
the shipped weights."""

from sizer.models.body_parser import BodyParserNet
from sizer.models.fc import FCParser
from sizer.models.features import farthest_points, size_one_hot
from sizer.models.parser import NeighbourhoodParser, ParserInput, ParserNet, ParserOutput
from sizer.models.poseshape import (
    PoseRegressor,
    PoseShapeNet,
    ShapeRegressor,
    SmoothBody,
    regressed_smooth_body,
)
from sizer.models.pretrained import load_pretrained, pretrained_classes
from sizer.models.registry import build_network, load_network
from sizer.models.sizer_net import SizerNet

__all__ = [
    "BodyParserNet",
    "FCParser",
    "NeighbourhoodParser",
    "ParserInput",
    "ParserNet",
    "ParserOutput",
    "PoseRegressor",
    "PoseShapeNet",
    "ShapeRegressor",
    "SizerNet",
    "SmoothBody",
    "build_network",
    "farthest_points",
    "load_network",
    "load_pretrained",
    "pretrained_classes",
    "regressed_smooth_body",
    "size_one_hot",
]
