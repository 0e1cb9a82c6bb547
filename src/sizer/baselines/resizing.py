"""The paper's resizing baselines (Table 2): error margin, average
prediction, and linear scaling with alignment."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sizer.garments import GarmentTemplate
from sizer.sizes import SIZES, size_index

__all__ = ["LinearScaling", "average_prediction", "error_margin"]


def _garments(values: Any, name: str) -> NDArray[np.float64]:
    array = np.asarray(values, dtype=np.float64)
    if array.ndim < 2 or array.shape[-1] != 3:
        raise ValueError(f"{name}: expected (..., m, 3), got {array.shape}")
    return array


def error_margin(garment_in: Any) -> NDArray[np.float64]:
    """The "error margin" baseline: the input size as the prediction, so its
    error is the change between the two ground-truth sizes."""
    return _garments(garment_in, "garment_in").copy()


def average_prediction(garments: Any) -> NDArray[np.float64]:
    """The "average prediction" baseline: the vertex-wise mean (m, 3) of a
    subject's garments in its available sizes, `garments` (n, m, 3)."""
    array = _garments(garments, "garments")
    if array.ndim != 3 or len(array) == 0:
        raise ValueError(f"garments: expected (n >= 1, m, 3), got {array.shape}")
    mean: NDArray[np.float64] = array.mean(axis=0)
    return mean


@dataclass
class LinearScaling:
    """The "linear scaling + alignment" baseline: scale the input garment
    about its centroid by per-axis ratios learned from training pairs of
    each (size_in, size_out), then translate it so its support loop (the
    neck for upper garments, the waist for lower ones: where it hangs from
    the body) is where the input's was.

    Build with `LinearScaling.fit(template, pairs)`.
    """

    template: GarmentTemplate
    ratios: dict[tuple[int, int], NDArray[np.float64]] = field(default_factory=dict)

    @property
    def support(self) -> NDArray[np.int64]:
        name = "neck" if self.template.layer == "upper" else "waist"
        return self.template.boundaries[name]

    @staticmethod
    def _spread(garment: NDArray[np.float64]) -> NDArray[np.float64]:
        spread: NDArray[np.float64] = garment.std(axis=0)
        return spread

    @classmethod
    def fit(
        cls, template: GarmentTemplate, pairs: Iterable[tuple[Any, Any, int | str, int | str]]
    ) -> LinearScaling:
        """Learn the ratios from `(garment_in, garment_out, size_in,
        size_out)` training pairs: per axis, the mean ratio of the output's
        spread (standard deviation about the centroid) to the input's."""
        collected: dict[tuple[int, int], list[NDArray[np.float64]]] = defaultdict(list)
        for garment_in, garment_out, size_in, size_out in pairs:
            source = _garments(garment_in, "garment_in")
            target = _garments(garment_out, "garment_out")
            key = (size_index(size_in, "size_in"), size_index(size_out, "size_out"))
            collected[key].append(cls._spread(target) / np.maximum(cls._spread(source), 1e-12))
        if not collected:
            raise ValueError("LinearScaling.fit: no training pairs")
        ratios = {key: np.mean(values, axis=0) for key, values in collected.items()}
        return cls(template, ratios)

    def predict(
        self, garment_in: Any, size_in: int | str, size_out: int | str
    ) -> NDArray[np.float64]:
        """The garment (m, 3) in `size_out`."""
        source = _garments(garment_in, "garment_in")
        if source.shape != (self.template.num_vertices, 3):
            raise ValueError(
                f"garment_in: expected ({self.template.num_vertices}, 3) for the "
                f"{self.template.name} template, got {source.shape}"
            )
        key = (size_index(size_in, "size_in"), size_index(size_out, "size_out"))
        if key[0] == key[1]:
            return source.copy()
        if key not in self.ratios:
            raise ValueError(
                f"no training pairs from {SIZES[key[0]]} to {SIZES[key[1]]}; "
                f"fitted: {sorted((SIZES[a], SIZES[b]) for a, b in self.ratios)}"
            )
        centre = source.mean(axis=0)
        scaled = centre + (source - centre) * self.ratios[key]
        shift = source[self.support].mean(axis=0) - scaled[self.support].mean(axis=0)
        prediction: NDArray[np.float64] = scaled + shift
        return prediction
