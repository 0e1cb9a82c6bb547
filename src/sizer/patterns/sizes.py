"""Size tables: garment measurements per letter size, the same for every
wearer.

Each class has its measurements at M and a grade (added per letter size
step, S -> M -> L -> XL). The grade rules follow common apparel grading
for regular-fit adult ranges: tops grade the chest 8 cm per size (men's
ranges; women's are nearer 5 cm), waist and hip 5-8 cm, body length
2-2.5 cm, sleeve 1-1.5 cm, shoulder 1.5 cm; trousers grade the waist and
hip 6 cm, the thigh 3.5 cm, the knee 2 cm and the leg opening 1.5 cm. The
base measurements at M are those of a regular-fit garment whose chart
size M is worn at a body chest of about 96-100 cm (tops) or a body hip of
about 98-102 cm (trousers): the chest ease of a regular knit tee is 6-10
cm at its chart size. All values are centimetres, finished garment
measurements (flat width x 2 for girths). The size chart gives a body
the size whose chest is nearest its chest + 8 cm (tops) or whose hip is
nearest its hip + 4 cm (trousers).

| t-shirt | S | M | L | XL | grade |
|---|---|---|---|---|---|
| chest | 96 | 104 | 112 | 120 | 8 |
| hem | 96 | 104 | 112 | 120 | 8 |
| length (high shoulder point to hem) | 68 | 70 | 72 | 74 | 2 |
| shoulder (across) | 44.5 | 46 | 47.5 | 49 | 1.5 |
| armhole depth (from the high shoulder point) | 23.5 | 25 | 26.5 | 28 | 1.5 |
| sleeve length | 19 | 20 | 21 | 22 | 1 |
| sleeve at the biceps | 35.5 | 38 | 40.5 | 43 | 2.5 |
| sleeve opening | 32 | 34 | 36 | 38 | 2 |
| neck width | 17.5 | 18 | 18.5 | 19 | 0.5 |
| front / back neck drop | 8.5 / 2.5 | 9 / 2.5 | 9.5 / 2.5 | 10 / 2.5 | 0.5 / 0 |

| pants | S | M | L | XL | grade |
|---|---|---|---|---|---|
| waist (relaxed band) | 74 | 80 | 86 | 92 | 6 |
| hip | 98 | 104 | 110 | 116 | 6 |
| thigh | 60.5 | 64 | 67.5 | 71 | 3.5 |
| knee | 46 | 48 | 50 | 52 | 2 |
| leg opening | 40.5 | 42 | 43.5 | 45 | 1.5 |
| front rise | 26 | 27 | 28 | 29 | 1 |
| inseam | 75 | 76 | 77 | 78 | 1 |

Shorts share the trousers' waist, hip, thigh and rise; their leg opening
is 57 / 60 / 63 / 66 cm (grade 3) and their inseam 19.5 / 20 / 20.5 /
21 cm (grade 0.5).

The other tops grade like the tee, long sleeves 1.5 cm a size; their
bases at M (chest / length / sleeve, cm) are polo 106 / 72 / 22, shirt
112 / 76 / 50 + a 6 cm cuff, dress shirt 106 / 80 / 51 + 6.5, hoodie
114 / 70 / 48 + 7 and a 36 cm hood, vest 100 / 70 / none, coat 118 / 90
/ 57 cut over a 116 cm hip. Their chart eases at the chest are 8 (polo,
dress shirt), 12 (shirt), 14 (hoodie), 4 (vest) and 18 cm (coat: worn
over clothes). The skirt: waist 80, hip 104, hem sweep 130 and length 55
cm at M, grading 6 / 6 / 8 / 1, chart hip + 4 cm.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from sizer.sizes import SIZES, size_steps

__all__ = ["SIZE_TABLES", "SizeTable", "chart_size", "garment_measurements"]


@dataclass(frozen=True)
class SizeTable:
    """Garment measurements (cm) at M and their grade per size step.

    Attributes:
        base, grade: by measurement name.
        chart: (garment measurement, body measurement, ease in cm): the
            shop's size chart picks the size whose garment measurement
            exceeds the body's by the ease nearest this.
    """

    base: dict[str, float]
    grade: dict[str, float]
    chart: tuple[str, str, float]

    def at(self, size: str) -> dict[str, float]:
        """The measurements of `size`, in metres."""
        steps = size_steps(size)
        return {
            name: (value + steps * self.grade.get(name, 0.0)) / 100.0
            for name, value in self.base.items()
        }


# Long sleeves grade 1.5 cm a size; the rest as the tee.
_TOP_GRADE = {
    "chest": 8.0,
    "hem": 8.0,
    "length": 2.0,
    "shoulder": 1.5,
    "armhole_depth": 1.5,
    "sleeve_length": 1.5,
    "biceps": 2.5,
    "neck_width": 0.5,
}

SIZE_TABLES = {
    "t-shirt": SizeTable(
        base={
            "chest": 104.0,
            "hem": 104.0,
            "length": 70.0,
            "shoulder": 46.0,
            "shoulder_drop": 4.5,
            "armhole_depth": 25.0,
            "sleeve_length": 20.0,
            "biceps": 38.0,
            "sleeve_opening": 34.0,
            "neck_width": 18.0,
            "front_neck_drop": 9.0,
            "back_neck_drop": 2.5,
        },
        grade={
            "chest": 8.0,
            "hem": 8.0,
            "length": 2.0,
            "shoulder": 1.5,
            "armhole_depth": 1.5,
            "sleeve_length": 1.0,
            "biceps": 2.5,
            "sleeve_opening": 2.0,
            "neck_width": 0.5,
            "front_neck_drop": 0.5,
        },
        chart=("chest", "chest", 8.0),
    ),
    "pants": SizeTable(
        base={
            "waist": 80.0,
            "hip": 104.0,
            "thigh": 64.0,
            "knee": 48.0,
            "leg_opening": 42.0,
            "rise": 27.0,
            "inseam": 76.0,
        },
        grade={
            "waist": 6.0,
            "hip": 6.0,
            "thigh": 3.5,
            "knee": 2.0,
            "leg_opening": 1.5,
            "rise": 1.0,
            "inseam": 1.0,
        },
        chart=("hip", "hip", 4.0),
    ),
    # A knit pique polo: the tee's block a little longer, with a collar
    # band and a buttoned placket.
    "polo": SizeTable(
        base={
            "chest": 106.0,
            "hem": 106.0,
            "length": 72.0,
            "shoulder": 46.0,
            "shoulder_drop": 4.5,
            "armhole_depth": 25.0,
            "sleeve_length": 22.0,
            "biceps": 39.0,
            "sleeve_opening": 35.0,
            "neck_width": 17.0,
            "front_neck_drop": 7.0,
            "back_neck_drop": 2.0,
            "collar_height": 4.0,
            "placket_width": 3.5,
            "placket_length": 14.0,
        },
        grade=_TOP_GRADE | {"sleeve_length": 1.0, "sleeve_opening": 2.0},
        chart=("chest", "chest", 8.0),
    ),
    # A woven casual shirt: long sleeves into cuffs, a collar band.
    "shirt": SizeTable(
        base={
            "chest": 112.0,
            "hem": 108.0,
            "length": 76.0,
            "shoulder": 47.0,
            "shoulder_drop": 4.5,
            "armhole_depth": 25.5,
            "sleeve_length": 50.0,
            "biceps": 40.0,
            "cuff": 25.0,
            "cuff_height": 6.0,
            "neck_width": 16.5,
            "front_neck_drop": 7.5,
            "back_neck_drop": 2.0,
            "collar_height": 4.5,
        },
        grade=_TOP_GRADE | {"cuff": 1.0},
        chart=("chest", "chest", 12.0),
    ),
    # Slimmer and longer than the casual shirt (tucked in).
    "dress-shirt": SizeTable(
        base={
            "chest": 106.0,
            "hem": 100.0,
            "length": 80.0,
            "shoulder": 46.0,
            "shoulder_drop": 4.5,
            "armhole_depth": 24.5,
            "sleeve_length": 51.0,
            "biceps": 37.0,
            "cuff": 24.0,
            "cuff_height": 6.5,
            "neck_width": 16.0,
            "front_neck_drop": 7.5,
            "back_neck_drop": 2.0,
            "collar_height": 4.0,
        },
        grade=_TOP_GRADE | {"cuff": 1.0},
        chart=("chest", "chest", 8.0),
    ),
    # A fleece hoodie: roomy, ribbed cuffs, a two-panel hood.
    "hoodie": SizeTable(
        base={
            "chest": 114.0,
            "hem": 106.0,
            "length": 70.0,
            "shoulder": 48.0,
            "shoulder_drop": 5.0,
            "armhole_depth": 26.5,
            "sleeve_length": 48.0,
            "biceps": 43.0,
            "cuff": 22.0,
            "cuff_height": 7.0,
            "neck_width": 19.0,
            "front_neck_drop": 9.0,
            "back_neck_drop": 2.5,
            "hood_height": 36.0,
        },
        grade=_TOP_GRADE | {"cuff": 1.0, "hood_height": 0.5},
        chart=("chest", "chest", 14.0),
    ),
    # A knit tank top: no sleeves, narrow shoulder straps.
    "vest": SizeTable(
        base={
            "chest": 100.0,
            "hem": 100.0,
            "length": 70.0,
            "shoulder": 31.0,
            "shoulder_drop": 4.0,
            "armhole_depth": 29.0,
            "neck_width": 19.0,
            "front_neck_drop": 12.0,
            "back_neck_drop": 5.0,
        },
        grade={key: _TOP_GRADE[key] for key in ("chest", "hem", "length", "armhole_depth")}
        | {"shoulder": 1.0, "neck_width": 0.5},
        chart=("chest", "chest", 4.0),
    ),
    # A woven coat to mid-thigh: cut over the hip, long sleeves, a collar.
    "coat": SizeTable(
        base={
            "chest": 118.0,
            "hip": 116.0,
            "hip_height": 34.0,
            "hem": 122.0,
            "length": 90.0,
            "shoulder": 48.0,
            "shoulder_drop": 4.5,
            "armhole_depth": 27.0,
            "sleeve_length": 57.0,
            "biceps": 44.0,
            "sleeve_opening": 32.0,
            "neck_width": 19.0,
            "front_neck_drop": 8.0,
            "back_neck_drop": 2.5,
            "collar_height": 6.0,
        },
        grade=_TOP_GRADE | {"hip": 8.0, "sleeve_opening": 1.5},
        chart=("chest", "chest", 18.0),
    ),
    # The trousers' table above the knee; the leg opening at mid-thigh.
    "shorts": SizeTable(
        base={
            "waist": 80.0,
            "hip": 104.0,
            "thigh": 64.0,
            "leg_opening": 60.0,
            "rise": 27.0,
            "inseam": 20.0,
        },
        grade={
            "waist": 6.0,
            "hip": 6.0,
            "thigh": 3.5,
            "leg_opening": 3.0,
            "rise": 1.0,
            "inseam": 0.5,
        },
        chart=("hip", "hip", 4.0),
    ),
    # An A-line skirt to the knee: front and back, a waistband.
    "skirt": SizeTable(
        base={
            "waist": 80.0,
            "hip": 104.0,
            "hip_depth": 19.0,
            "hem": 130.0,
            "length": 55.0,
            "waistband": 4.0,
        },
        grade={"waist": 6.0, "hip": 6.0, "hem": 8.0, "length": 1.0},
        chart=("hip", "hip", 4.0),
    ),
}


def garment_measurements(garment_class: str, size: str) -> dict[str, float]:
    """The size table's measurements of `garment_class` in `size` (m)."""
    if garment_class not in SIZE_TABLES:
        raise ValueError(
            f"no size table for garment class {garment_class!r}; have {sorted(SIZE_TABLES)}"
        )
    return SIZE_TABLES[garment_class].at(size)


def chart_size(garment_class: str, body: Any) -> str:
    """The size the class's size chart gives a body (`sizer.body.measure`'s
    result): the one whose chart measurement exceeds the body's by the
    chart's ease most nearly (chest + 8 cm for tops, hip + 4 cm for
    trousers)."""
    if garment_class not in SIZE_TABLES:
        raise ValueError(
            f"no size table for garment class {garment_class!r}; have {sorted(SIZE_TABLES)}"
        )
    table = SIZE_TABLES[garment_class]
    garment, measured, ease = table.chart
    wanted = getattr(body, measured) + ease
    return min(SIZES, key=lambda size: abs(table.at(size)[garment] * 100 - wanted))
