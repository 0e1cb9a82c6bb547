"""Input checking shared by the public modules.

Every public function converts its arguments here, once, at the entry:
vertices become C-contiguous float32 (any real dtype is accepted; float64 is
rounded to float32, the precision of the kernels), faces and index arrays
become int32/int64 when every value fits (otherwise a ValueError), and a
wrong shape raises a ValueError saying what was expected and what came.
CPU torch tensors (any dtype, bfloat16 included) are accepted wherever
arrays are. Scalar arguments go through `count` and `number`, so a
negative, huge, fractional or NaN value is a ValueError too, never an
OverflowError from the binding or numpy.

Mesh objects — a sizer `Mesh`, a `trimesh.Trimesh`, anything with
`vertices` and `faces` — are accepted wherever a function takes
`vertices, faces` (`mesh_arrays`), and point-set objects (those, and a
`trimesh.PointCloud`) wherever it takes points. They are recognised by
their attributes, so trimesh is never imported here.
"""

from __future__ import annotations

import math
import operator
from typing import Any

import numpy as np
from numpy.typing import DTypeLike, NDArray


def _is_array(value: Any) -> bool:
    return isinstance(value, np.ndarray) or (hasattr(value, "detach") and hasattr(value, "cpu"))


def mesh_parts(value: Any) -> tuple[Any, Any] | None:
    """`(vertices, faces)` of a mesh object, or None for anything else."""
    if _is_array(value):
        return None
    vertices, faces = getattr(value, "vertices", None), getattr(value, "faces", None)
    if vertices is None or faces is None:
        return None
    return vertices, faces


def vertices_of(value: Any) -> Any:
    """The coordinates of a mesh or point-cloud object; any other value as is."""
    if _is_array(value) or isinstance(value, list | tuple):
        return value
    vertices = getattr(value, "vertices", None)
    return value if vertices is None else vertices


def mesh_arrays(vertices: Any, faces: Any | None, *rest: Any) -> tuple[Any, ...]:
    """The arguments of a function called either as `f(vertices, faces,
    *rest)` or as `f(mesh, *rest)`: returns `(vertices, faces, *rest)`.

    Given a mesh object in place of the vertices, the positional arguments
    after it have landed one place to the right of where they belong
    (`closest_points(mesh, points)` puts the points into `faces`), so they
    move back one place; `rest`'s last slot is then empty.

    Raises:
        ValueError: faces missing beside plain vertices, or given both as
            a mesh and as an array.
    """
    parts = mesh_parts(vertices)
    if parts is None:
        if faces is None:
            raise ValueError("faces are missing: pass vertices and faces, or one mesh")
        return (vertices, faces, *rest)
    if faces is not None:
        if not rest or rest[-1] is not None:
            raise ValueError("pass either a mesh or vertices and faces, not both")
        rest = (faces, *rest[:-1])
    return (*parts, *rest)


def required(value: Any, name: str) -> Any:
    """`value`, or a ValueError naming the missing argument."""
    if value is None:
        raise ValueError(f"{name} is missing")
    return value


def to_numpy(value: Any, name: str) -> NDArray[Any]:
    """An ndarray view of `value` (arrays, sequences or CPU torch tensors)."""
    if hasattr(value, "detach") and hasattr(value, "cpu"):
        tensor = value.detach().cpu()
        try:
            value = tensor.numpy()
        except TypeError:  # dtypes numpy lacks (bfloat16): widen losslessly
            if not tensor.is_floating_point():
                raise ValueError(f"{name}: unsupported tensor dtype {tensor.dtype}") from None
            value = tensor.double().numpy()
    try:
        array = np.asarray(value)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name}: cannot be read as an array ({error})") from None
    if array.dtype == object:
        raise ValueError(f"{name}: expected a numeric array, got ragged or object data")
    return array


def _require_real(array: NDArray[Any], name: str) -> None:
    if array.dtype.kind not in "fiu":
        raise ValueError(f"{name}: expected real numbers, got dtype {array.dtype}")


def float_array(
    value: Any, name: str, shape: tuple[int | None, ...], dtype: DTypeLike = np.float32
) -> NDArray[Any]:
    """`value` as a C-contiguous float array of the given shape (None = any)."""
    array = to_numpy(value, name)
    _require_real(array, name)
    check_shape(array, name, shape)
    return np.ascontiguousarray(array, dtype=dtype)


def points(value: Any, name: str, *, batched: bool | None = None) -> NDArray[np.float32]:
    """Points `(N, 3)`, or `(B, N, 3)` when `batched`; either when None. A
    mesh or point-cloud object gives its vertices."""
    array = to_numpy(vertices_of(value), name)
    _require_real(array, name)
    if batched is None:
        if array.ndim not in (2, 3):
            raise ValueError(f"{name}: expected shape (N, 3) or (B, N, 3), got {array.shape}")
    else:
        check_shape(array, name, (None, None, 3) if batched else (None, 3))
    if array.shape[-1] != 3:
        raise ValueError(f"{name}: expected 3 coordinates per row, got shape {array.shape}")
    return np.ascontiguousarray(array, dtype=np.float32)


def integer_array(
    value: Any, name: str, shape: tuple[int | None, ...], dtype: type[np.integer[Any]] = np.int32
) -> NDArray[Any]:
    """`value` as C-contiguous integers of `dtype`; floats are accepted only
    when every value is a whole number, and values must fit the type."""
    array = to_numpy(value, name)
    check_shape(array, name, shape)
    if array.dtype.kind == "f":
        if not np.all(np.isfinite(array)) or not np.all(np.mod(array, 1) == 0):
            raise ValueError(f"{name}: expected integers, got non-integral floats")
    elif array.dtype.kind not in "iu":
        raise ValueError(f"{name}: expected integers, got dtype {array.dtype}")
    if array.size:
        info = np.iinfo(dtype)
        low, high = array.min(), array.max()
        if low < info.min or high > info.max:
            raise ValueError(f"{name}: values {low}..{high} do not fit {np.dtype(dtype).name}")
    return np.ascontiguousarray(array, dtype=dtype)


def faces(value: Any, num_vertices: int, name: str = "faces") -> NDArray[np.int32]:
    """Triangles `(F, 3)` as int32, every index in `[0, num_vertices)`."""
    array = to_numpy(value, name)
    if array.dtype != np.int32:  # int32 input (the usual case) needs no copy
        array = integer_array(array, name, (None, 3), dtype=np.int64)
    check_shape(array, name, (None, 3))
    if array.size:
        low, high = int(array.min()), int(array.max())
        if low < 0 or high >= num_vertices:
            bad = int(np.argwhere((array < 0) | (array >= num_vertices))[0, 0])
            raise ValueError(
                f"{name}: row {bad} is {array[bad].tolist()}; expected indices in "
                f"[0, {num_vertices}) for a mesh of {num_vertices} vertices"
            )
    return np.ascontiguousarray(array, dtype=np.int32)


def check_shape(array: NDArray[Any], name: str, shape: tuple[int | None, ...]) -> None:
    """Raise unless `array.shape` matches `shape` (None matches any size)."""
    if array.ndim != len(shape) or any(
        want is not None and got != want for got, want in zip(array.shape, shape, strict=True)
    ):
        expected = "(" + ", ".join("?" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"{name}: expected shape {expected}, got {array.shape}")


def require_nonempty(array: NDArray[Any], name: str, axis: int = -2) -> None:
    if array.shape[axis] == 0:
        raise ValueError(f"{name}: the mesh is empty")


def count(value: Any, name: str, minimum: int = 0, maximum: int = 2**63 - 1) -> int:
    """`value` as a Python int in `[minimum, maximum]` (integral floats are
    accepted; bools, fractions and NaN are not)."""
    if isinstance(value, bool):
        raise ValueError(f"{name}: expected an integer, got {value!r}")
    try:
        number = operator.index(value)
    except TypeError:
        if not (isinstance(value, float | np.floating) and math.isfinite(value) and value % 1 == 0):
            raise ValueError(f"{name}: expected an integer, got {value!r}") from None
        number = int(value)
    if not minimum <= number <= maximum:
        wanted = f">= {minimum}" if maximum == 2**63 - 1 else f"in [{minimum}, {maximum}]"
        raise ValueError(f"{name}: expected an integer {wanted}, got {number}")
    return number


def number(value: Any, name: str, *, minimum: float = -math.inf, positive: bool = False) -> float:
    """`value` as a finite float, at least `minimum` (above 0 when `positive`)."""
    try:
        result = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number, got {value!r}") from None
    if positive and not (math.isfinite(result) and result > 0):
        raise ValueError(f"{name}: expected a positive number, got {value!r}")
    if not (math.isfinite(result) and result >= minimum):
        wanted = f"a finite number >= {minimum}" if minimum > -math.inf else "a finite number"
        raise ValueError(f"{name}: expected {wanted}, got {value!r}")
    return result
