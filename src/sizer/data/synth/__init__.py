"""The synthetic SIZER-style dataset: graded garments draped on sampled
subjects with newton's cloth solver (needs the `sim` extra)."""

from sizer.data.synth.drape import DrapeResult, DrapeSettings, drape, panel_rest
from sizer.data.synth.generate import GENERATOR_VERSION, PRESETS, Preset, plan, synthesize
from sizer.data.synth.grading import GRADING, Grade, scale_factors
from sizer.data.synth.outfit import GarmentStats, Outfit, dress
from sizer.data.synth.scan import scan_like

__all__ = [
    "GENERATOR_VERSION",
    "GRADING",
    "PRESETS",
    "DrapeResult",
    "DrapeSettings",
    "GarmentStats",
    "Grade",
    "Outfit",
    "Preset",
    "drape",
    "dress",
    "panel_rest",
    "plan",
    "scale_factors",
    "scan_like",
    "synthesize",
]
