"""The synthetic SIZER-style dataset: garments draped on sampled subjects
with newton's cloth solver (needs the `sim` extra). Generator v2 sews them
from size-table patterns (`sewn`, `sewing`) in drawn cloths (`fabric`); generator v1 drapes graded
cuts of the wearer's body (`outfit`, `drape`, `grading`)."""

from sizer.data.synth.drape import DrapeResult, DrapeSettings, drape, panel_rest
from sizer.data.synth.fabric import FABRICS, Cloth, draw_cloth, with_cloth
from sizer.data.synth.generate import GENERATOR_VERSION, PRESETS, Preset, plan, synthesize
from sizer.data.synth.grading import GRADING, Grade, scale_factors
from sizer.data.synth.outfit import GarmentStats, Outfit, dress
from sizer.data.synth.register import register_dataset
from sizer.data.synth.scan import scan_like
from sizer.data.synth.sewing import (
    SEWING,
    Guide,
    SewingResult,
    SewingSettings,
    SimulationFailedError,
    SimulationOverBudgetError,
    simulate_sewing,
)
from sizer.data.synth.sewn import SewnGarmentStats, dress_sewn

__all__ = [
    "FABRICS",
    "GENERATOR_VERSION",
    "GRADING",
    "PRESETS",
    "SEWING",
    "Cloth",
    "DrapeResult",
    "DrapeSettings",
    "GarmentStats",
    "Grade",
    "Guide",
    "Outfit",
    "Preset",
    "SewingResult",
    "SewingSettings",
    "SewnGarmentStats",
    "SimulationFailedError",
    "SimulationOverBudgetError",
    "drape",
    "draw_cloth",
    "dress",
    "dress_sewn",
    "panel_rest",
    "plan",
    "register_dataset",
    "scale_factors",
    "scan_like",
    "simulate_sewing",
    "synthesize",
    "with_cloth",
]
