"""A self-contained interactive HTML viewer: one file with the meshes as
JSON and a small canvas renderer in plain JavaScript (drag to turn, wheel
to zoom, a checkbox per layer name, a size switch over the layers that
have a size, a heat-map toggle over those that have heat colours). It
loads nothing: no scripts, styles or fonts from anywhere, so it opens
offline and can be mailed around.

Plus `heat_colors`, the colour map the heat maps use.
"""

from __future__ import annotations

import html
import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sizer import _arrays

__all__ = ["ViewerLayer", "heat_colors", "write_viewer"]

# A perceptually ordered ramp (dark blue, teal, yellow), sampled from low to high.
_RAMP = np.array(
    [
        [0.27, 0.00, 0.33],
        [0.23, 0.32, 0.55],
        [0.13, 0.57, 0.55],
        [0.37, 0.79, 0.38],
        [0.99, 0.91, 0.14],
    ]
)


def heat_colors(values: Any, vmax: float | None = None) -> NDArray[np.float64]:
    """Per-vertex RGB in [0, 1] (V, 3) for non-negative `values` (V,), from
    0 to `vmax` (default: the largest value)."""
    scalars = np.asarray(values, dtype=np.float64)
    if scalars.ndim != 1 or not np.all(np.isfinite(scalars)):
        raise ValueError(f"values: expected (V,) finite numbers, got shape {scalars.shape}")
    top = float(scalars.max()) if vmax is None else float(vmax)
    position = np.clip(scalars / top, 0.0, 1.0) if top > 0 else np.zeros_like(scalars)
    scaled = position * (len(_RAMP) - 1)
    low = np.minimum(scaled.astype(int), len(_RAMP) - 2)
    fraction = (scaled - low)[:, None]
    colors: NDArray[np.float64] = _RAMP[low] * (1 - fraction) + _RAMP[low + 1] * fraction
    return colors


@dataclass(frozen=True)
class ViewerLayer:
    """One mesh in the viewer.

    Attributes:
        name: its checkbox; layers sharing a name share one checkbox (a
            garment in several sizes).
        vertices: (V, 3) in metres; faces: (F, 3). A mesh object (a sizer
            `Mesh`, a `trimesh.Trimesh`) may stand in `vertices`, no faces.
        color: one RGB in [0, 1] or per-vertex colours (V, 3).
        legend: what the heat colours mean ("gap to the body, 0 to 30 mm").
        size: a size label: the layer shows only while the page's size
            switch is on that size (None: always).
        heat: per-vertex colours (V, 3) (e.g. `heat_colors`) shown instead
            of `color` while the heat-map toggle is on.
        visible: whether its checkbox starts ticked.
    """

    name: str
    vertices: Any
    faces: Any = None
    color: tuple[float, float, float] | Any = (0.8, 0.8, 0.8)
    legend: str = ""
    size: str | None = None
    heat: Any | None = None
    visible: bool = True


def _colours(value: Any, name: str, count: int) -> list[int]:
    colors = np.asarray(value, dtype=np.float64)
    if colors.shape not in ((3,), (count, 3)):
        raise ValueError(f"{name} must be one RGB or ({count}, 3), got {colors.shape}")
    per_vertex = np.broadcast_to(colors, (count, 3))
    result: list[int] = np.round(np.clip(per_vertex, 0, 1) * 255).astype(np.int64).ravel().tolist()
    return result


def _payload(layer: ViewerLayer) -> dict[str, Any]:
    vertices, faces = _arrays.mesh_arrays(layer.vertices, layer.faces)
    vertices = _arrays.points(vertices, f"{layer.name}: vertices", batched=False)
    faces = _arrays.faces(faces, len(vertices))
    heat = layer.heat
    return {
        "name": layer.name,
        "legend": layer.legend,
        "size": layer.size,
        "visible": bool(layer.visible),
        # Tenths of a millimetre are finer than any screen shows, and keep
        # the file small.
        "vertices": np.round(vertices.astype(np.float64) * 1e4).astype(np.int64).ravel().tolist(),
        "faces": faces.astype(np.int64).ravel().tolist(),
        "colors": _colours(layer.color, f"{layer.name}: color", len(vertices)),
        "heat": None if heat is None else _colours(heat, f"{layer.name}: heat", len(vertices)),
    }


# The page's state lives in the URL fragment (`#size=XL&heat=1&hide=body`),
# so a link opens the same view; after each draw the page writes what it
# drew onto <body data-...> (read by tests and scripts).
_PAGE = """<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ margin: 0; font: 14px sans-serif; background: #fff; }}
#panel {{ position: absolute; top: 8px; left: 8px; background: #fffd; padding: 6px 10px; }}
#sizes label {{ margin-right: 8px; }}
canvas {{ display: block; width: 100vw; height: 100vh; cursor: grab; }}
</style></head>
<body><div id="panel"><b>{title}</b><div id="sizes"></div><div id="heat"></div>
<div id="layers"></div><small>drag: turn &middot; wheel: zoom</small></div>
<canvas id="view"></canvas>
<script id="meshes" type="application/json">{data}</script>
<script>
window.onerror = message => {{ document.body.dataset.error = message; }};
const layers = JSON.parse(document.getElementById("meshes").textContent);
const initialSize = {size};
const canvas = document.getElementById("view"), ctx = canvas.getContext("2d");
let yaw = 0, pitch = 0, zoom = 1, dragging = null;
const names = [...new Set(layers.map(layer => layer.name))];
const sizes = [...new Set(layers.filter(layer => layer.size).map(layer => layer.size))];
const legends = [...new Set(layers.filter(layer => layer.heat).map(layer => layer.legend))];
const state = {{
  size: sizes.includes(initialSize) ? initialSize : sizes[0] || null,
  heat: false,
  hidden: new Set(names.filter(name => !layers.some(l => l.name === name && l.visible))),
}};
function readHash() {{
  const params = new URLSearchParams(location.hash.slice(1));
  if (sizes.includes(params.get("size"))) state.size = params.get("size");
  if (params.has("heat")) state.heat = params.get("heat") === "1";
  if (params.has("hide")) state.hidden = new Set(params.get("hide").split(",").filter(Boolean));
}}
function writeHash() {{
  const params = new URLSearchParams();
  if (state.size) params.set("size", state.size);
  params.set("heat", state.heat ? "1" : "0");
  params.set("hide", [...state.hidden].join(","));
  location.hash = params.toString();
}}
let lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
for (const layer of layers) {{
  for (let i = 0; i < layer.vertices.length; i++) {{
    const c = i % 3, v = layer.vertices[i] / 1e4;
    lo[c] = Math.min(lo[c], v); hi[c] = Math.max(hi[c], v);
  }}
}}
const centre = lo.map((l, c) => (l + hi[c]) / 2);
const extent = Math.max(...hi.map((h, c) => h - lo[c]), 1e-9);
const controls = {{ sizes: {{}}, names: {{}}, heat: null }};
function control(type, text, onchange) {{
  const row = document.createElement("label"), input = document.createElement("input");
  input.type = type; input.name = type === "radio" ? "size" : text;
  input.onchange = () => {{ onchange(input.checked); writeHash(); draw(); }};
  row.append(input, " " + text);
  return [row, input];
}}
for (const size of sizes) {{
  const [row, input] = control("radio", size, on => {{ if (on) state.size = size; }});
  controls.sizes[size] = input;
  document.getElementById("sizes").append(row);
}}
if (legends.length) {{
  const [row, input] = control("checkbox", "heat map: " + legends.join("; "),
    on => {{ state.heat = on; }});
  controls.heat = input;
  document.getElementById("heat").append(row);
}}
for (const name of names) {{
  const [row, input] = control("checkbox", name,
    on => {{ on ? state.hidden.delete(name) : state.hidden.add(name); }});
  controls.names[name] = input;
  document.getElementById("layers").append(row, document.createElement("br"));
}}
function syncControls() {{
  for (const size of sizes) controls.sizes[size].checked = size === state.size;
  if (controls.heat) controls.heat.checked = state.heat;
  for (const name of names) controls.names[name].checked = !state.hidden.has(name);
}}
function shown(layer) {{
  return !state.hidden.has(layer.name) && (!layer.size || layer.size === state.size);
}}
function draw() {{
  const w = canvas.width = canvas.clientWidth, h = canvas.height = canvas.clientHeight;
  const scale = zoom * 0.9 * Math.min(w, h) / extent;
  const cy = Math.cos(yaw), sy = Math.sin(yaw), cp = Math.cos(pitch), sp = Math.sin(pitch);
  const faces = [];
  layers.forEach((layer, index) => {{
    if (!shown(layer)) return;
    const colors = state.heat && layer.heat ? layer.heat : layer.colors;
    const n = layer.vertices.length / 3, p = new Float64Array(3 * n);
    for (let i = 0; i < n; i++) {{
      // Z is up and the subject faces -Y: turn about Z (yaw), then tilt.
      const x = layer.vertices[3 * i] / 1e4 - centre[0];
      const y = layer.vertices[3 * i + 1] / 1e4 - centre[1];
      const z = layer.vertices[3 * i + 2] / 1e4 - centre[2];
      const rx = cy * x - sy * y, ry = sy * x + cy * y;
      p[3 * i] = rx; p[3 * i + 1] = cp * z - sp * ry; p[3 * i + 2] = sp * z + cp * ry;
    }}
    for (let f = 0; f < layer.faces.length; f += 3) {{
      const a = 3 * layer.faces[f], b = 3 * layer.faces[f + 1], c = 3 * layer.faces[f + 2];
      const ux = p[b] - p[a], uy = p[b + 1] - p[a + 1], uz = p[b + 2] - p[a + 2];
      const vx = p[c] - p[a], vy = p[c + 1] - p[a + 1], vz = p[c + 2] - p[a + 2];
      const nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx;
      // (screen x, screen y, depth) is a left-handed frame, so this cross
      // product is minus the outward normal: a face looks at the camera
      // (which looks along +depth) when nz > 0.
      if (nz <= 0) continue;
      const length = Math.hypot(nx, ny, nz) || 1;
      // Lit from the camera and a little above it.
      const shade = 0.35 + 0.65 * Math.max(0, (nz - 0.5 * ny) / length / 1.118);
      faces.push([p[a + 2] + p[b + 2] + p[c + 2] - index * 0.045, layer, p, f, shade, colors]);
    }}
  }});
  faces.sort((s, t) => t[0] - s[0]);
  ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, w, h);
  for (const [, layer, p, f, shade, colors] of faces) {{
    const a = 3 * layer.faces[f], b = 3 * layer.faces[f + 1], c = 3 * layer.faces[f + 2];
    const rgb = [0, 1, 2].map(
      k => ((colors[a + k] + colors[b + k] + colors[c + k]) / 3 * shade) | 0);
    ctx.fillStyle = ctx.strokeStyle = "rgb(" + rgb.join(",") + ")";
    ctx.beginPath();
    for (let k = 0; k < 3; k++) {{
      const v = 3 * layer.faces[f + k];
      const X = w / 2 + p[v] * scale, Y = h / 2 - p[v + 1] * scale;
      k ? ctx.lineTo(X, Y) : ctx.moveTo(X, Y);
    }}
    ctx.closePath(); ctx.fill(); ctx.stroke();
  }}
  Object.assign(document.body.dataset, {{
    drawn: faces.length, size: state.size || "", heat: state.heat ? "1" : "0",
    layers: layers.filter(shown).map(layer => layer.name + (layer.size ? " " + layer.size : ""))
      .join("|"),
  }});
}}
canvas.onmousedown = e => {{ dragging = [e.clientX, e.clientY]; }};
window.onmouseup = () => {{ dragging = null; }};
window.onmousemove = e => {{
  if (!dragging) return;
  yaw -= (e.clientX - dragging[0]) * 0.01; pitch += (e.clientY - dragging[1]) * 0.01;
  pitch = Math.max(-1.5, Math.min(1.5, pitch)); dragging = [e.clientX, e.clientY]; draw();
}};
canvas.onwheel = e => {{ e.preventDefault(); zoom *= Math.exp(-e.deltaY * 0.001); draw(); }};
window.onresize = draw;
window.onhashchange = () => {{ readHash(); syncControls(); draw(); }};
readHash(); syncControls(); draw();
</script></body></html>
"""


def write_viewer(
    path: str | os.PathLike[str],
    layers: Sequence[ViewerLayer],
    title: str = "sizer",
    size: str | None = None,
) -> None:
    """Write the viewer of `layers` to `path` (one self-contained .html);
    `size` is where the size switch starts (default: the first layer's
    size)."""
    if not layers:
        raise ValueError("write_viewer: no layers")
    data = json.dumps([_payload(layer) for layer in layers], separators=(",", ":"))
    # JSON inside <script> must not close the element early.
    data = data.replace("</", "<\\/")
    start = json.dumps(size).replace("</", "<\\/")
    page = _PAGE.format(title=html.escape(title), data=data, size=start)
    with open(path, "w", encoding="utf-8") as handle:
        handle.write(page)
