"""How each array of a sample is coded in a pack: positions as whole
numbers of `QUANTUM` (0.1 mm) minus a prediction of them; what can be
rebuilt exactly (a sewn garment's faces, a scan-like mesh) by the recipe it
was made with, checked at packing time.

Positions are predicted in two steps. First from the sample's own
parameters, in decoding order (each needs only what came before it):

- `body` (the body under the clothing): the body model at the sample's
  β and θ with its personal detail drawn again from its seed, which is
  how the generator made it; what is left is float noise;
- `registration`: the body (it equals the body wherever no garment
  covers it);
- `garment/<class>`: the class template fitted to the body at β, θ;
- the raw drapes and a stored scan: nothing.

What is left is then predicted over its mesh (the body's faces, the
template's, the drape's rebuilt faces), vertex by vertex in index order,
by the parallelogram rule: a vertex whose triangle shares an edge with a
triangle of vertices before it is predicted as `a + b - c` (exact for a
locally flat, evenly meshed surface: cloth mostly is); else from one
earlier neighbour. The residuals are stored as little-endian int32 split
into byte planes (the high bytes of small residuals are runs of zeros the
entropy coder folds away); the record of a sample is lzma-compressed as a
whole by `sizer.data.packing.container`.

A first-step prediction only has to be the same where the sample is
unpacked as where it was packed up to float noise: an integer off by one
is 0.1 mm, and the generator's samples lie on that grid. What would
change a prediction for real (another body model, another class
template) is recorded in the pack's header and checked before anything
is decoded.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sizer.data.packing.predict import Predictor
from sizer.data.packing.predict import mesh_residual as _mesh_residual
from sizer.data.packing.predict import mesh_undo as _mesh_undo
from sizer.data.store import from_grid_steps, grid_steps

__all__ = [
    "ArrayRecord",
    "decode_arrays",
    "encode_arrays",
    "quantized",
]

TOLERANCE = 1e-4  # m: what a rebuilt array may differ from its original by
# dtypes an array may be declared with (no object arrays: no pickle)
DTYPES = ("<f4", "<f8", "<i4", "<i8", "<u1", "|b1", "|u1")
MAX_ELEMENTS = 50_000_000  # per array: a declared shape beyond this is refused


quantized = grid_steps


def _dequantized(integers: NDArray[np.int64], dtype: str) -> NDArray[Any]:
    return from_grid_steps(integers, dtype)


def _planes(integers: NDArray[np.int64]) -> bytes:
    """int32 values split into their four byte planes (low bytes first)."""
    little = np.ascontiguousarray(integers.astype("<i4"))
    return little.view(np.uint8).reshape(-1, 4).T.tobytes()


def _from_planes(data: bytes, count: int) -> NDArray[np.int64]:
    planes = np.frombuffer(data, dtype=np.uint8).reshape(4, count)
    integers: NDArray[np.int64] = (
        np.ascontiguousarray(planes.T).view("<i4").ravel().astype(np.int64)
    )
    return integers


@dataclass
class ArrayRecord:
    """How one array is stored: its key, codec, dtype and shape, the codec's
    parameters and the length of its payload (bytes)."""

    key: str
    codec: str
    dtype: str
    shape: tuple[int, ...]
    size: int = 0
    params: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {
            "key": self.key,
            "codec": self.codec,
            "dtype": self.dtype,
            "shape": list(self.shape),
            "size": self.size,
            "params": self.params,
        }


def _prediction(
    key: str, arrays: dict[str, NDArray[Any]], predictor: Predictor, seed: int
) -> NDArray[np.float64] | None:
    """What `key` is predicted by from the arrays decoded before it (None:
    nothing but its mesh)."""
    if key == "body" and "betas" in arrays and "pose" in arrays:
        return predictor.body_under(arrays, seed)
    if key == "registration" and "body" in arrays:
        return np.asarray(arrays["body"], dtype=np.float64)
    if key.startswith("garment/") and "betas" in arrays and "pose" in arrays:
        return predictor.fitted_template(key.removeprefix("garment/"), arrays)
    return None


def _sums(integers: NDArray[np.int64]) -> list[int]:
    """Per column the sum of an array's grid steps, then the sum of their
    magnitudes: what a rebuilt array is checked against."""
    return [int(total) for total in integers.sum(axis=0)] + [int(np.abs(integers).sum())]


def _check_sums(key: str, integers: NDArray[np.int64], stored: Any) -> None:
    """A rebuilt array against its stored sums. A prediction made with other
    float rounding moves a few values by one step (each 0.1 mm, within
    what a pack promises), so the sums may differ by 1 % of the values;
    a wrong prediction or codec moves them all."""
    found = _sums(integers)
    if not (isinstance(stored, list) and len(stored) == len(found)):
        raise ValueError(f"array {key!r}: no checksums")
    allowed = 2 + len(integers) // 100
    if any(
        abs(a - b) > allowed * (3 if k == 3 else 1)
        for k, (a, b) in enumerate(zip(found, stored, strict=True))
    ):
        raise ValueError(
            f"array {key!r}: rebuilt values do not match their checksums (the body model, "
            "the class template or the pack's codec is not the one it was packed with)"
        )


def _digest(array: NDArray[Any]) -> str:
    return hashlib.sha256(np.ascontiguousarray(array).tobytes()).hexdigest()


def _garment_stats(arrays: dict[str, NDArray[Any]]) -> dict[str, dict[str, Any]]:
    if "stats" not in arrays:
        return {}
    return {stats["garment_class"]: stats for stats in json.loads(str(arrays["stats"]))}


# The order a sample is coded in: every prediction's inputs come first
# (and, sorted, each `.../faces` before its `.../vertices`).
_FIRST = ("betas", "pose", "trans", "stats", "body", "registration")


def _order(keys: list[str]) -> list[str]:
    first = [key for key in _FIRST if key in keys]
    return first + sorted(key for key in keys if key not in first)


def _is_positions(key: str, array: NDArray[Any]) -> bool:
    return (
        array.dtype.kind == "f"
        and array.ndim == 2
        and array.shape[1] == 3
        and key != "pose"
        and bool(np.isfinite(array).all())
        and float(np.abs(array).max(initial=0.0)) < 1e4
    )


def encode_arrays(
    arrays: dict[str, NDArray[Any]], predictor: Predictor, seed: int, scan_seed: int | None
) -> tuple[list[ArrayRecord], bytes]:
    """A sample's arrays as records and one payload (every record's bytes in
    order). Arrays are decoded from it in the same order, so each
    prediction sees exactly the values the decoder will have."""
    records: list[ArrayRecord] = []
    payload: list[bytes] = []
    decoded: dict[str, NDArray[Any]] = {}
    garments = _garment_stats(arrays)
    keys = _order([key for key in arrays if key != "meta"])
    scan = "scan/vertices" in arrays and _scan_rebuilt(arrays, predictor, scan_seed)
    for key in keys:
        array = np.asarray(arrays[key])
        if scan and key.startswith("scan/"):
            if key == "scan/vertices":
                records.append(ArrayRecord(key, "scan", "", (), params={"seed": scan_seed}))
            continue
        record, data = _encode_one(key, array, decoded, predictor, seed, garments)
        records.append(record)
        payload.append(data)
        decoded[key] = _decode_one(record, data, decoded, predictor, seed)
    return records, b"".join(payload)


def _encode_one(
    key: str,
    array: NDArray[Any],
    decoded: dict[str, NDArray[Any]],
    predictor: Predictor,
    seed: int,
    garments: dict[str, dict[str, Any]],
) -> tuple[ArrayRecord, bytes]:
    if array.dtype.kind == "U":
        if array.ndim != 0:
            raise ValueError(f"array {key!r}: text arrays must be 0-d, got shape {array.shape}")
        data = str(array).encode("utf-8")
        return ArrayRecord(key, "text", "", (), len(data)), data
    dtype = array.dtype.newbyteorder("<").str if array.dtype.itemsize > 1 else array.dtype.str
    if dtype not in DTYPES:
        raise ValueError(f"array {key!r}: dtype {array.dtype} cannot be packed")
    name = key.split("/")[1] if key.startswith("raw/") and key.endswith("/faces") else None
    if name is not None and name in garments and predictor.spacing is not None:
        stats = garments[name]
        try:
            faces = predictor.sewn_faces(name, stats["size"], stats["design"])
        except (KeyError, TypeError, ValueError):
            faces = None
        if faces is not None and faces.shape == array.shape and np.array_equal(faces, array):
            params = {"class": name, "size": stats["size"], "design": stats["design"]}
            params["sha256"] = _digest(faces.astype("<i4"))
            return ArrayRecord(key, "sewn-faces", dtype, array.shape, 0, params), b""
    if _is_positions(key, array):
        integers = quantized(array)
        prediction = _prediction(key, decoded, predictor, seed)
        predicted = prediction is not None and prediction.shape == array.shape
        if prediction is not None and predicted:
            integers = integers - quantized(prediction)
        residual = _mesh_residual(integers, predictor.rule(key, decoded, len(array)))
        if np.abs(residual).max(initial=0) < 2**31:
            data = _planes(residual.ravel())
            record = ArrayRecord(key, "positions", dtype, array.shape, len(data))
            record.params.update(predict=predicted, sums=_sums(quantized(array)))
            return record, data
    if array.dtype.kind in "iu" and array.ndim == 2 and array.size:
        # Faces and the like: differences down each column.
        integers = array.astype(np.int64)
        residual = np.diff(integers, axis=0, prepend=np.zeros((1, array.shape[1]), np.int64))
        if np.abs(residual).max() < 2**31:
            data = _planes(residual.ravel())
            return ArrayRecord(key, "columns", dtype, array.shape, len(data)), data
    data = np.ascontiguousarray(array.astype(dtype)).tobytes()
    return ArrayRecord(key, "exact", dtype, array.shape, len(data)), data


def _scan_rebuilt(arrays: dict[str, NDArray[Any]], predictor: Predictor, seed: int | None) -> bool:
    """Whether the scan-like mesh comes out of the registration as packed
    (it does when the registration was on the grid when the scan was made,
    as the generator makes them now)."""
    if seed is None or "registration" not in arrays or "scan/faces" not in arrays:
        return False
    registration = _dequantized(quantized(arrays["registration"]), "<f4")
    vertices, faces = predictor.scan(registration, seed)
    stored_vertices, stored_faces = arrays["scan/vertices"], arrays["scan/faces"]
    return (
        faces.shape == stored_faces.shape
        and bool(np.array_equal(faces, stored_faces))
        and vertices.shape == stored_vertices.shape
        and float(np.abs(vertices - stored_vertices).max(initial=0.0)) <= TOLERANCE
    )


def _decode_one(
    record: ArrayRecord,
    data: bytes,
    decoded: dict[str, NDArray[Any]],
    predictor: Predictor,
    seed: int,
) -> NDArray[Any]:
    key, shape = record.key, record.shape
    count = int(np.prod(shape)) if shape else 1
    if record.codec == "text":
        return np.array(data.decode("utf-8"))
    if record.codec == "exact":
        return np.frombuffer(data, dtype=record.dtype).reshape(shape).copy()
    if record.codec == "columns":
        residual = _from_planes(data, count).reshape(shape)
        return np.cumsum(residual, axis=0).astype(record.dtype)
    if record.codec == "positions":
        residual = _from_planes(data, count).reshape(shape)
        integers = _mesh_undo(residual, predictor.rule(key, decoded, shape[0]))
        if record.params.get("predict"):
            prediction = _prediction(key, decoded, predictor, seed)
            if prediction is None or prediction.shape != shape:
                raise ValueError(f"array {key!r}: its prediction cannot be made here")
            integers = integers + quantized(prediction)
        _check_sums(key, integers, record.params.get("sums"))
        return _dequantized(integers, record.dtype)
    if record.codec == "sewn-faces":
        params = record.params
        faces = predictor.sewn_faces(params["class"], params["size"], params["design"])
        if faces.shape != shape or _digest(faces.astype("<i4")) != params["sha256"]:
            raise ValueError(
                f"array {key!r}: the garment's pattern no longer sews into the faces packed "
                "(the pattern programs or the triangulation changed since)"
            )
        return faces.astype(record.dtype)
    raise ValueError(f"array {key!r}: unknown codec {record.codec!r}")


def decode_arrays(
    records: list[ArrayRecord], payload: bytes, predictor: Predictor, seed: int
) -> dict[str, NDArray[Any]]:
    """The arrays of `encode_arrays`' records and payload."""
    decoded: dict[str, NDArray[Any]] = {}
    position = 0
    for record in records:
        if record.codec == "scan":
            if "registration" not in decoded:
                raise ValueError("a scan to rebuild from a registration the record lacks")
            vertices, faces = predictor.scan(decoded["registration"], int(record.params["seed"]))
            decoded["scan/vertices"], decoded["scan/faces"] = vertices, faces
            continue
        data = payload[position : position + record.size]
        position += record.size
        decoded[record.key] = _decode_one(record, data, decoded, predictor, seed)
    return decoded
