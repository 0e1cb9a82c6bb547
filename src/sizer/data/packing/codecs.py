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

import contextlib
import hashlib
import json
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sizer.data.store import from_grid_steps, grid_steps

__all__ = [
    "ArrayRecord",
    "Predictor",
    "decode_arrays",
    "encode_arrays",
    "parallelograms",
    "quantized",
]

TOLERANCE = 1e-4  # m: what a rebuilt array may differ from its original by
# dtypes an array may be declared with (no object arrays: no pickle)
DTYPES = ("<f4", "<f8", "<i4", "<i8", "<u1", "|b1", "|u1")
MAX_ELEMENTS = 50_000_000  # per array: a declared shape beyond this is refused


quantized = grid_steps


def _dequantized(integers: NDArray[np.int64], dtype: str) -> NDArray[Any]:
    return from_grid_steps(integers, dtype)


def parallelograms(faces: NDArray[np.integer[Any]], count: int) -> NDArray[np.int64]:
    """How each of `count` vertices is predicted from vertices before it,
    (count, 3): `(a, b, c)` for `a + b - c` (v's triangle `a b v` shares
    the edge `a b` with a triangle `a b c`, all before v); `(a, -1, -1)`
    for its latest earlier neighbour `a`; `(-1, -1, -1)` for none (the
    previous vertex then, or zero for the first). Where a vertex has
    several parallelograms, the one of its first triangle (in face order)
    counts."""
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    rule = np.full((count, 3), -1, dtype=np.int64)
    if len(faces) == 0:
        return rule
    if faces.min() < 0 or faces.max() >= count:
        raise ValueError(f"faces name vertices outside 0..{count - 1}")
    # One entry per corner: the corner and the edge opposite it.
    corner = faces.T.ravel()  # (3F,): every face's first corners, then seconds, thirds
    first = np.roll(faces, -1, axis=1).T.ravel()
    second = np.roll(faces, -2, axis=1).T.ravel()
    low, high = np.minimum(first, second), np.maximum(first, second)
    face_order = np.tile(np.arange(len(faces)), 3)
    # Entries of one edge next to each other, by face order within it; an
    # entry's mate is its neighbour in that order (the other triangle on a
    # manifold edge).
    order = np.lexsort((face_order, high, low))
    same_next = (low[order][1:] == low[order][:-1]) & (high[order][1:] == high[order][:-1])
    mate = np.full(len(corner), -1, dtype=np.int64)
    mate[order[:-1][same_next]] = order[1:][same_next]
    before = np.full(len(corner), -1, dtype=np.int64)
    before[order[1:][same_next]] = order[:-1][same_next]
    mate = np.where(mate >= 0, mate, before)
    # A parallelogram for `corner`: its edge and its mate's corner all before it.
    valid = (mate >= 0) & (high < corner)
    valid[valid] = corner[mate[valid]] < corner[valid]
    candidates = np.flatnonzero(valid)
    candidates = candidates[np.lexsort((face_order[candidates], corner[candidates]))]
    vertices, firsts = np.unique(corner[candidates], return_index=True)
    chosen = candidates[firsts]
    rule[vertices] = np.stack([low[chosen], high[chosen], corner[mate[chosen]]], axis=1)
    # Otherwise the latest earlier neighbour.
    ends = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    ends = np.concatenate([ends, ends[:, ::-1]])
    earlier = ends[ends[:, 1] < ends[:, 0]]
    latest = np.full(count, -1, dtype=np.int64)
    np.maximum.at(latest, earlier[:, 0], earlier[:, 1])
    alone = rule[:, 2] < 0
    rule[alone, 0] = latest[alone]
    return rule


def _mesh_residual(integers: NDArray[np.int64], rule: NDArray[np.int64]) -> NDArray[np.int64]:
    """What `parallelograms`' rule leaves of `integers` (n, 3)."""
    prediction = np.zeros_like(integers)
    flat = rule[:, 2] >= 0
    single = ~flat & (rule[:, 0] >= 0)
    prediction[flat] = integers[rule[flat, 0]] + integers[rule[flat, 1]] - integers[rule[flat, 2]]
    prediction[single] = integers[rule[single, 0]]
    alone = np.flatnonzero(~flat & ~single)
    alone = alone[alone > 0]
    prediction[alone] = integers[alone - 1]
    residual: NDArray[np.int64] = integers - prediction
    return residual


def _mesh_undo(residual: NDArray[np.int64], rule: NDArray[np.int64]) -> NDArray[np.int64]:
    """The integers whose `_mesh_residual` is `residual` (vertex by vertex,
    each prediction needing the vertices before it: in the Rust core)."""
    from sizer._core import parallelogram_undo

    values: NDArray[np.int64] = parallelogram_undo(
        np.ascontiguousarray(residual, dtype=np.int64), np.ascontiguousarray(rule, dtype=np.int64)
    )
    return values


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


@contextlib.contextmanager
def _one_thread() -> Iterator[None]:
    """torch on one thread meanwhile, as the generator's workers run: a
    threaded sum rounds differently in the last bit, and a prediction
    rounded otherwise than at packing moves a value by one step."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)


class Predictor:
    """The predictions of a dataset's samples, from the body model and the
    class templates of this installation (each sample's seed given per
    call; the meshes' prediction rules made once)."""

    def __init__(self, body: Any, spacing: float | None) -> None:
        self.body = body
        self.spacing = spacing
        self._rules: dict[str, NDArray[np.int64]] = {}

    def _parameters(self, arrays: dict[str, NDArray[Any]]) -> tuple[Any, Any]:
        import torch

        dtype = self.body.template.dtype
        betas = torch.tensor(np.asarray(arrays["betas"])[None], dtype=dtype)
        pose = torch.tensor(np.asarray(arrays["pose"])[None], dtype=dtype)
        return betas, pose

    def body_under(self, arrays: dict[str, NDArray[Any]], seed: int) -> NDArray[np.float64]:
        """The body under the clothing as the generator made it."""
        import torch

        from sizer.data.synth.outfit import personal_details

        betas, pose = self._parameters(arrays)
        with torch.no_grad(), _one_thread():
            smooth = self.body(betas, pose).vertices[0].double().cpu().numpy()
            details = personal_details(self.body, smooth, seed)
            offsets = torch.tensor(details[None], dtype=self.body.template.dtype)
            detailed = self.body(betas, pose, offsets=offsets)
        vertices: NDArray[np.float64] = detailed.vertices[0].double().cpu().numpy()
        return vertices

    def fitted_template(self, name: str, arrays: dict[str, NDArray[Any]]) -> NDArray[np.float64]:
        """Class `name`'s template fitted to the body at the sample's β, θ."""
        import torch

        from sizer.garments import garment_vertices, template

        betas, pose = self._parameters(arrays)
        with torch.no_grad(), _one_thread():
            fitted = garment_vertices(self.body, template(name, self.body), betas, pose)
        vertices: NDArray[np.float64] = fitted[0].double().cpu().numpy()
        return vertices

    def sewn_faces(self, name: str, size: str, design: dict[str, Any]) -> NDArray[np.int32]:
        """The faces of class `name`'s pattern in `size` and `design`, sewn."""
        from sizer.patterns import sewn_faces
        from sizer.patterns.design import Design
        from sizer.patterns.programs import pattern

        if self.spacing is None:
            raise ValueError("the pack's generator settings give no sewing spacing")
        drafted = pattern(name, size, Design(**design))
        faces: NDArray[np.int32] = sewn_faces(drafted, self.spacing).astype(np.int32)
        return faces

    def scan(
        self, registration: NDArray[Any], seed: int
    ) -> tuple[NDArray[np.float32], NDArray[np.int32]]:
        """The scan-like mesh of a registration, as the generator makes it."""
        from sizer.data.synth.scan import scan_like

        return scan_like(registration, self.body.faces.cpu().numpy(), seed=seed)

    def _faces(self, name: str) -> NDArray[np.int64]:
        """The body's faces ("body") or class template's ("garment/<class>")."""
        if name == "body":
            faces: NDArray[np.int64] = self.body.faces.cpu().numpy().astype(np.int64)
            return faces
        from sizer.garments import template

        return np.asarray(template(name.removeprefix("garment/"), self.body).faces, np.int64)

    def rule(self, key: str, arrays: dict[str, NDArray[Any]], count: int) -> NDArray[np.int64]:
        """The mesh prediction rule (`parallelograms`) of array `key`, over
        the faces its vertices have: the body's, the class template's, or
        the sample's own stored `.../faces` (decoded before it)."""
        if key in ("body", "registration"):
            name = "body"
        elif key.startswith("garment/"):
            name = key
        else:
            faces_key = key.removesuffix("/vertices") + "/faces"
            if not key.endswith("/vertices") or faces_key not in arrays:
                return np.full((count, 3), -1, dtype=np.int64)
            return parallelograms(arrays[faces_key], count)
        if name not in self._rules:
            self._rules[name] = parallelograms(self._faces(name), count)
        rule = self._rules[name]
        if len(rule) != count:
            raise ValueError(f"array {key!r}: {count} vertices, its mesh has {len(rule)}")
        return rule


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
