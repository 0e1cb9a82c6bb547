"""Reading the official SMPL model files (`.pkl`) and their `.npz`
conversions, without chumpy or scipy.

SMPL's pickles hold chumpy arrays and a scipy sparse joint regressor. The
unpickler here admits only the classes those files use, replacing chumpy
and scipy objects with small stand-ins that keep their array payload, and
refuses anything else, so a pickle cannot run arbitrary code.
"""

from __future__ import annotations

import io
import math
import os
import pickle
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sizer.body.data import SMPL_JOINT_NAMES, BodyModelData, regions_from_weights

__all__ = ["load_smpl"]

REQUIRED = ("v_template", "shapedirs", "J_regressor", "weights", "kintree_table", "f")


class _StateHolder:
    """Stands in for a chumpy or scipy object: keeps the state it is given."""

    def __init__(self, *args: Any) -> None:
        self.args = args
        self.state: Any = None

    def __setstate__(self, state: Any) -> None:
        self.state = state


class _Chumpy(_StateHolder):
    """A chumpy `Ch`: its value is the array under `x` in its state."""


class _ScipySparse(_StateHolder):
    """A scipy sparse matrix: data/indices/indptr (or row/col) in its state."""


# (module, name) pairs SMPL pickles reference, with what to build instead.
_NUMPY = {
    ("numpy.core.multiarray", "_reconstruct"),
    ("numpy._core.multiarray", "_reconstruct"),
    ("numpy.core.multiarray", "scalar"),
    ("numpy._core.multiarray", "scalar"),
    ("numpy", "ndarray"),
    ("numpy", "dtype"),
}
_BUILTINS = {("copy_reg", "_reconstructor"), ("copyreg", "_reconstructor")}
# Protocol-2 pickles written by Python 3 store bytes as _codecs.encode(str).


class _NumericArray(np.ndarray):
    """What a pickled array is rebuilt as: its state must be numbers in a
    byte string, which numpy checks against the shape before allocating.
    An object dtype would allocate (and fill) whatever shape the pickle
    names from a few bytes."""

    def __setstate__(self, state: Any) -> None:
        try:
            _, _, dtype, _, data = state
        except (TypeError, ValueError):
            raise pickle.UnpicklingError("refusing an array state of another form") from None
        if not isinstance(dtype, np.dtype) or dtype.hasobject:
            raise pickle.UnpicklingError(f"refusing an array of dtype {dtype!r}")
        if not isinstance(data, bytes | bytearray):
            raise pickle.UnpicklingError("refusing an array whose data is not bytes")
        super().__setstate__(state)


def _reconstruct(subtype: Any, shape: Any, dtype: Any) -> Any:
    """numpy's pickled-array constructor, admitting only the empty array
    numpy's own pickles start from (the data comes after, in `__setstate__`,
    checked against the shape): a crafted shape cannot allocate gigabytes.
    The array is a `_NumericArray` whatever `subtype` the pickle names."""
    from numpy._core import multiarray

    if not (isinstance(subtype, type) and issubclass(subtype, np.ndarray)):
        raise pickle.UnpicklingError(f"refusing to reconstruct {subtype!r}")
    if tuple(np.atleast_1d(np.asarray(shape, dtype=np.int64)).tolist()) != (0,):
        raise pickle.UnpicklingError(f"refusing an array reconstructed at shape {shape!r}")
    return multiarray._reconstruct(_NumericArray, shape, dtype)


def _scalar(dtype: Any, *data: Any) -> Any:
    from numpy._core import multiarray

    return multiarray.scalar(dtype, *data)


def _copyreg_reconstructor(cls: Any, base: Any, state: Any) -> Any:
    import copyreg

    return copyreg._reconstructor(cls, base, state)  # type: ignore[attr-defined]


def _encode(text: str, encoding: str = "utf-8") -> bytes:
    if encoding != "latin1":  # what Python 3's protocol-2 pickles use
        raise pickle.UnpicklingError(f"refusing _codecs.encode(..., {encoding!r})")
    return text.encode("latin1")


class _RestrictedUnpickler(pickle.Unpickler):
    """Admits the classes SMPL files use and nothing else. Every callable it
    hands out is made afresh for this unpickler: a pickle may set attributes
    on what it gets (BUILD), and must not change state that outlives it (the
    real `copyreg._reconstructor`, our stand-in classes)."""

    def find_class(self, module: str, name: str) -> Any:
        def fresh(function: Any) -> Any:
            def call(*args: Any) -> Any:
                return function(*args)

            return call

        if (module, name) in _NUMPY:
            if name in ("dtype", "ndarray"):
                return getattr(np, name)  # built-in types: attributes cannot be set
            return fresh(_reconstruct if name == "_reconstruct" else _scalar)
        if (module, name) in _BUILTINS:
            return fresh(_copyreg_reconstructor)
        if module in ("__builtin__", "builtins") and name == "object":
            return object
        if (module, name) == ("_codecs", "encode"):
            return fresh(_encode)
        if module == "chumpy" or module.startswith("chumpy."):
            return type(name, (_Chumpy,), {})
        if module.startswith("scipy.sparse") and name in ("csc_matrix", "csr_matrix", "coo_matrix"):
            return type(name, (_ScipySparse,), {})
        raise pickle.UnpicklingError(f"refusing to load {module}.{name}")


def _to_array(value: Any, name: str) -> NDArray[Any]:
    """A dense ndarray from whatever the file stored under `name`."""
    if isinstance(value, _Chumpy):
        state = getattr(value, "state", None)
        state = state if isinstance(state, dict) else {}
        if "x" not in state:
            raise ValueError(f"{name}: a chumpy object without an array value")
        return _to_array(state["x"], name)
    if isinstance(value, _ScipySparse):
        return _sparse_to_dense(value, name)
    array = np.asarray(value)
    if array.dtype == object:
        raise ValueError(f"{name}: expected a numeric array, got {type(value).__name__}")
    return array


# A joint regressor's dense size: SMPL-X's is 55 x 10,475; 50 M entries
# (400 MB) leaves room for any body model and refuses a crafted shape.
_DENSE_LIMIT = 50_000_000


def _sparse_to_dense(matrix: _ScipySparse, name: str) -> NDArray[np.float64]:
    state = getattr(matrix, "state", None)
    state = state if isinstance(state, dict) else {}
    shape = state.get("_shape") or state.get("shape") or ()
    kind = type(matrix).__name__
    try:
        dense_shape = tuple(int(s) for s in shape)
        if len(dense_shape) != 2 or min(dense_shape) < 0 or math.prod(dense_shape) > _DENSE_LIMIT:
            raise ValueError(f"a {dense_shape} matrix is not a joint regressor")
        dense = np.zeros(dense_shape)
        data = np.asarray(state["data"], dtype=np.float64)
        if kind == "coo_matrix":
            np.add.at(dense, (np.asarray(state["row"]), np.asarray(state["col"])), data)
            return dense
        indices, indptr = np.asarray(state["indices"]), np.asarray(state["indptr"])
        major = np.repeat(np.arange(len(indptr) - 1), np.diff(indptr))
        rows, cols = (indices, major) if kind == "csc_matrix" else (major, indices)
        np.add.at(dense, (rows, cols), data)
        return dense
    except (KeyError, TypeError, ValueError, IndexError, OverflowError) as error:
        raise ValueError(f"{name}: unreadable sparse matrix ({error})") from None


def _read_pkl(path: Path) -> dict[str, Any]:
    raw = path.read_bytes()
    try:
        # SMPL's pickles were written by Python 2; latin1 reads their arrays.
        content = _RestrictedUnpickler(io.BytesIO(raw), encoding="latin1").load()
    except pickle.UnpicklingError as error:
        raise ValueError(f"{path}: {error}") from None
    except Exception as error:  # a crafted pickle can raise nearly any type
        raise ValueError(
            f"{path}: not a readable SMPL pickle ({type(error).__name__}: {error})"
        ) from None
    if not isinstance(content, dict):
        raise ValueError(f"{path}: expected a pickled dict, got {type(content).__name__}")
    return content


def _read_npz(path: Path) -> dict[str, Any]:
    try:
        # Our own handle: np.load leaves its file open when the zip is torn.
        with open(path, "rb") as handle, np.load(handle, allow_pickle=False) as archive:
            return {key: archive[key] for key in archive.files}
    except ValueError as error:
        raise ValueError(
            f"{path}: {error} (store J_regressor densely; pickled objects are not loaded)"
        ) from None
    except (OSError, EOFError, zipfile.BadZipFile, MemoryError, RuntimeError) as error:
        raise ValueError(f"{path}: not a readable .npz ({type(error).__name__}: {error})") from None


def load_smpl(path: str | os.PathLike[str]) -> BodyModelData:
    """Read an SMPL-layout model: a `.pkl` as released, or an `.npz` with the
    same keys (`v_template`, `shapedirs`, `posedirs` (optional),
    `J_regressor`, `weights`, `kintree_table`, `f`).

    Raises:
        FileNotFoundError: no such file.
        ValueError: unknown suffix, missing key, wrong shape, or a pickle
            that references any class other than numpy, chumpy or scipy
            sparse ones.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no such body model file: {path}")
    suffix = path.suffix.lower()
    if suffix == ".pkl":
        content = _read_pkl(path)
    elif suffix == ".npz":
        content = _read_npz(path)
    else:
        raise ValueError(f"{path}: unknown body model format {suffix!r}; expected .pkl or .npz")
    missing = [key for key in REQUIRED if key not in content]
    if missing:
        raise ValueError(f"{path}: missing {', '.join(missing)}")
    try:
        return _model_data(path, content)
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from None
    except (TypeError, IndexError, LookupError, MemoryError, OverflowError) as error:
        # Keys of the wrong kind (a string for an array, ragged nesting).
        raise ValueError(f"{path}: unusable content ({type(error).__name__}: {error})") from None


def _model_data(path: Path, content: dict[str, Any]) -> BodyModelData:
    arrays = {key: _to_array(content[key], key) for key in REQUIRED}
    template = arrays["v_template"].astype(np.float64)
    vertex_count = len(template)
    shapedirs = arrays["shapedirs"].astype(np.float64)
    if shapedirs.ndim == 2:  # some conversions flatten (V * 3, S)
        shapedirs = shapedirs.reshape(vertex_count, 3, -1)
    posedirs = None
    if "posedirs" in content:
        raw = _to_array(content["posedirs"], "posedirs").astype(np.float64)
        if raw.ndim != 3 or raw.shape[:2] != (vertex_count, 3):
            raise ValueError(f"posedirs: expected shape ({vertex_count}, 3, P), got {raw.shape}")
        posedirs = raw.reshape(vertex_count * 3, -1).T  # (P, 3 V)
    kintree = arrays["kintree_table"].astype(np.int64)
    if kintree.ndim != 2 or kintree.shape[0] != 2:
        raise ValueError(f"kintree_table: expected shape (2, J), got {kintree.shape}")
    parents = _parents_from_kintree(kintree)
    weights = arrays["weights"].astype(np.float64)
    joint_count = len(parents)
    names = (
        SMPL_JOINT_NAMES
        if joint_count == len(SMPL_JOINT_NAMES)
        else tuple(f"joint{j}" for j in range(joint_count))
    )
    if weights.shape != (vertex_count, joint_count):
        raise ValueError(
            f"weights: expected shape ({vertex_count}, {joint_count}), got {weights.shape}"
        )
    regions = (
        regions_from_weights(weights, names)
        if names == SMPL_JOINT_NAMES
        else np.zeros(vertex_count, dtype=np.int8)
    )
    return BodyModelData(
        name=str(path),
        template=template,
        faces=arrays["f"].astype(np.int32),
        shapedirs=shapedirs,
        posedirs=posedirs,
        joint_regressor=arrays["J_regressor"].astype(np.float64),
        weights=weights,
        parents=parents,
        joint_names=names,
        region_labels=regions,
    )


def _parents_from_kintree(kintree: NDArray[np.int64]) -> NDArray[np.int64]:
    """Parent per joint from SMPL's (2, J) table: row 0 parents, row 1 ids;
    the root's parent is stored as -1 or 2^32 - 1."""
    parents_of = dict(zip(kintree[1].tolist(), kintree[0].tolist(), strict=True))
    count = kintree.shape[1]
    if sorted(parents_of) != list(range(count)):
        raise ValueError("kintree_table: joint ids must be 0 .. J - 1")
    parents = np.array([parents_of[j] for j in range(count)], dtype=np.int64)
    parents[parents >= count] = -1
    return parents
