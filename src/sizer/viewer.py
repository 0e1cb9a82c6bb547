"""A self-contained interactive HTML viewer: one file with the meshes as
JSON and a small canvas renderer in plain JavaScript (drag to turn, wheel
to zoom, a checkbox per layer). It loads nothing: no scripts, styles or
fonts from anywhere, so it opens offline and can be mailed around.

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
    """One mesh in the viewer: a name, vertices (V, 3) in metres, faces
    (F, 3) (or a mesh object as `vertices`, a sizer `Mesh` or a
    `trimesh.Trimesh`, and no faces), and either one RGB colour in [0, 1] or
    per-vertex colours (V, 3) (e.g. `heat_colors`); `legend` describes a
    heat map's range."""

    name: str
    vertices: Any
    faces: Any = None
    color: tuple[float, float, float] | Any = (0.8, 0.8, 0.8)
    legend: str = ""


def _payload(layer: ViewerLayer) -> dict[str, Any]:
    vertices, faces = _arrays.mesh_arrays(layer.vertices, layer.faces)
    vertices = _arrays.points(vertices, f"{layer.name}: vertices", batched=False)
    faces = _arrays.faces(faces, len(vertices))
    colors = np.asarray(layer.color, dtype=np.float64)
    if colors.shape not in ((3,), (len(vertices), 3)):
        raise ValueError(
            f"{layer.name}: color must be one RGB or ({len(vertices)}, 3), got {colors.shape}"
        )
    per_vertex = np.broadcast_to(colors, (len(vertices), 3))
    return {
        "name": layer.name,
        "legend": layer.legend,
        # Tenths of a millimetre are finer than any screen shows, and keep
        # the file small.
        "vertices": np.round(vertices.astype(np.float64) * 1e4).astype(np.int64).ravel().tolist(),
        "faces": faces.astype(np.int64).ravel().tolist(),
        "colors": np.round(np.clip(per_vertex, 0, 1) * 255).astype(np.int64).ravel().tolist(),
    }


_PAGE = """<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ margin: 0; font: 14px sans-serif; background: #fff; }}
#panel {{ position: absolute; top: 8px; left: 8px; background: #fffd; padding: 6px 10px; }}
canvas {{ display: block; width: 100vw; height: 100vh; cursor: grab; }}
</style></head>
<body><div id="panel"><b>{title}</b><div id="layers"></div>
<small>drag: turn &middot; wheel: zoom</small></div><canvas id="view"></canvas>
<script id="meshes" type="application/json">{data}</script>
<script>
const layers = JSON.parse(document.getElementById("meshes").textContent);
const canvas = document.getElementById("view"), ctx = canvas.getContext("2d");
let yaw = 0, pitch = 0, zoom = 1, dragging = null;
const shown = layers.map(() => true);
let lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
for (const layer of layers) {{
  for (let i = 0; i < layer.vertices.length; i++) {{
    const c = i % 3, v = layer.vertices[i] / 1e4;
    lo[c] = Math.min(lo[c], v); hi[c] = Math.max(hi[c], v);
  }}
}}
const centre = lo.map((l, c) => (l + hi[c]) / 2);
const extent = Math.max(...hi.map((h, c) => h - lo[c]), 1e-9);
const list = document.getElementById("layers");
layers.forEach((layer, index) => {{
  const row = document.createElement("label");
  const box = document.createElement("input");
  box.type = "checkbox"; box.checked = true;
  box.onchange = () => {{ shown[index] = box.checked; draw(); }};
  row.append(box, " " + layer.name + (layer.legend ? " (" + layer.legend + ")" : ""));
  list.append(row, document.createElement("br"));
}});
function draw() {{
  const w = canvas.width = canvas.clientWidth, h = canvas.height = canvas.clientHeight;
  const scale = zoom * 0.9 * Math.min(w, h) / extent;
  const cy = Math.cos(yaw), sy = Math.sin(yaw), cp = Math.cos(pitch), sp = Math.sin(pitch);
  const faces = [];
  layers.forEach((layer, index) => {{
    if (!shown[index]) return;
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
      faces.push([p[a + 2] + p[b + 2] + p[c + 2] - index * 0.045, layer, p, f, shade]);
    }}
  }});
  faces.sort((s, t) => t[0] - s[0]);
  ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, w, h);
  for (const [, layer, p, f, shade] of faces) {{
    const a = 3 * layer.faces[f], b = 3 * layer.faces[f + 1], c = 3 * layer.faces[f + 2];
    const rgb = [0, 1, 2].map(
      k => ((layer.colors[a + k] + layer.colors[b + k] + layer.colors[c + k]) / 3 * shade) | 0);
    ctx.fillStyle = ctx.strokeStyle = "rgb(" + rgb.join(",") + ")";
    ctx.beginPath();
    for (let k = 0; k < 3; k++) {{
      const v = 3 * layer.faces[f + k];
      const X = w / 2 + p[v] * scale, Y = h / 2 - p[v + 1] * scale;
      k ? ctx.lineTo(X, Y) : ctx.moveTo(X, Y);
    }}
    ctx.closePath(); ctx.fill(); ctx.stroke();
  }}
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
draw();
</script></body></html>
"""


def write_viewer(
    path: str | os.PathLike[str], layers: Sequence[ViewerLayer], title: str = "sizer"
) -> None:
    """Write the viewer of `layers` to `path` (one self-contained .html)."""
    if not layers:
        raise ValueError("write_viewer: no layers")
    data = json.dumps([_payload(layer) for layer in layers], separators=(",", ":"))
    # JSON inside <script> must not close the element early.
    data = data.replace("</", "<\\/")
    page = _PAGE.format(title=html.escape(title), data=data)
    with open(path, "w", encoding="utf-8") as handle:
        handle.write(page)
