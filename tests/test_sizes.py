"""Size labels: one order, one check, the same error everywhere."""

from __future__ import annotations

import numpy as np
import pytest

from sizer.apps.resize import check_size
from sizer.sizes import SIZES, size_index, size_steps


def test_labels_and_indices_name_the_same_sizes() -> None:
    assert SIZES == ("S", "M", "L", "XL")
    for index, label in enumerate(SIZES):
        assert size_index(label) == index
        assert size_index(index) == index
        assert size_index(np.int64(index)) == index
    assert [size_steps(label) for label in SIZES] == [-1, 0, 1, 2]


@pytest.mark.parametrize("bad", ["XXL", "m", "", -1, 4, 1.0, True, None, [1]])
def test_anything_else_is_refused_with_the_callers_name(bad: object) -> None:
    with pytest.raises(ValueError, match=r"^size_out: expected"):
        size_index(bad, "size_out")


def test_the_applications_take_labels_only() -> None:
    assert check_size("XL") == 3
    with pytest.raises(ValueError, match="size_in: expected a size label"):
        check_size(2, "size_in")  # type: ignore[arg-type]
