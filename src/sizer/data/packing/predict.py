"""What a pack predicts positions by: the sample's own parameters (the
body model at its β and θ with its personal detail, the fitted class
templates: `Predictor`) and its meshes (the parallelogram rule over the
body's, a template's or a drape's faces: `parallelograms`, undone vertex
by vertex in the Rust core). `sizer.data.packing.codecs` codes what they
leave."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["Predictor", "mesh_residual", "mesh_undo", "parallelograms"]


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


def mesh_residual(integers: NDArray[np.int64], rule: NDArray[np.int64]) -> NDArray[np.int64]:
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


def mesh_undo(residual: NDArray[np.int64], rule: NDArray[np.int64]) -> NDArray[np.int64]:
    """The integers whose `mesh_residual` is `residual` (vertex by vertex,
    each prediction needing the vertices before it: in the Rust core)."""
    from sizer._core import parallelogram_undo

    values: NDArray[np.int64] = parallelogram_undo(
        np.ascontiguousarray(residual, dtype=np.int64), np.ascontiguousarray(rule, dtype=np.int64)
    )
    return values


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
