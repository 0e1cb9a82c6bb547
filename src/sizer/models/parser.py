"""ParserNet (paper Sec. 4.2, eq. 6): a garment layer, or the body under the
clothing, as a convex combination of input-mesh vertices over each output
vertex's geodesic neighbourhood, `G_i = Σ_{j ∈ 𝒩_i} W_ij M_j`.

Two architectures predict the logits of `W`:

- `"local"` (default): a global code of the mesh from the flattened
  features (position relative to the mesh centre, normal) of 256 evenly
  spread vertices through a small MLP; registrations are in
  correspondence, so the code knows which vertex is where (a PointNet's
  pooled code, which does not, left the t-shirt at 8.4 mm against 4.0).
  Each output vertex's logits over its K neighbours are the sum of a
  learned per-vertex bias, a per-vertex linear readout of the code at
  rank `readout_rank` (the dense network's last layer is such a readout
  at the rank of its hidden width), and one network shared by every
  vertex reading its neighbourhood (positions relative to its cut-out
  point and normals of the K neighbours, in the fixed geodesic order), its
  rest position on the template and the code. `m K (1 + rank)` per-vertex
  parameters and about 0.3 M shared ones (1.0 M in all for the t-shirt,
  1.2 % of the dense network).
- `"dense"` (paper-faithful): the flattened input mesh features (vertices
  and normals) through fully connected layers to K logits per output
  vertex. Its last layer alone has `hidden · m · K` weights.

Both start at the template's cut-out `W = I^g` (the `body_weights` rows;
Fig. 3 of the paper): `W = (1 - mix) I^g + mix S` with `S` the softmax of
the predicted logits plus `log(I^g + 0.01)` (a blurred cut-out) and `mix`
a buffer that starts at 0, so an untrained network reproduces `I^g M`
exactly. (A softmax alone can only approach the cut-out by pushing the
other neighbours' weights to nearly zero, where their gradients vanish.)
Training sets `mix` by a fixed schedule (`sizer.training`): the softmax
branch is first supervised alone (`soft_vertices = S M`; the paper's
pretraining of `W` towards `I^g` plays the same part), then blended in
until `W = S`. (An earlier learned gate `sigmoid(g)` stayed shut for a
whole run of the polo: its gradient at the cut-out is first-order in the
loss terms, and the Laplacian's can outweigh the vertex term's.) `W`
stays convex: a mix of two convex rows. With `residual` (ParserNet,
"local"), a per-vertex offset read from the shared network is added,
`G = W M + r`: sewn cloth hangs where no input vertex lies (a loose hem, a
skirt between the legs), out of reach of any convex combination.
The garment network is `ParserNet` (here), the body network
`BodyParserNet` (`sizer.models.body_parser`); both are a
`NeighbourhoodParser`, which holds everything above.
The body network's neighbourhoods get one more slot, the smooth body
vertex from the pose/shape regressors. Its cut-out is per input: the input
vertex itself on the visible skin (the paper's `I^s M`) and the smooth body
slot under the clothing, from `skin`, the vertices the worn garment
classes leave bare (known wherever the garment layers are parsed); the
network also reads `skin`, and training refines the start (near the
boundary, where cloth is tight). With the smooth slot as the only start
and no `skin` the network had to tell a forearm in a long sleeve from a
bare one by geometry alone; it gave every vertex some garment covers the
smooth body (9.8 mm off where such a vertex was bare, against 0.1 mm on
vertices no garment covers), its softmax saturated there.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn

from sizer.body import BodyModel
from sizer.garments import GarmentTemplate
from sizer.garments.template import NEIGHBOURHOOD
from sizer.geometry import geodesic_knn, torch_gather_sum
from sizer.geometry.differentiable import torch_vertex_normals
from sizer.models.features import farthest_points, zero_linear

__all__ = ["NeighbourhoodParser", "ParserInput", "ParserNet", "ParserOutput"]

SOFT_FLOOR = 0.01  # added to the cut-out weights before the softmax's log
GLOBAL_POINTS = 256
# Scales the per-vertex logits' parameters: Adam moves a parameter by about
# lr a step, and at lr 1e-3 unscaled logits moved 0.25 in an epoch of the
# t-shirt, far slower than the dense network's last layer (whose logits
# sum 256 such moves).
VERTEX_LOGIT_SCALE = 100.0
# The residual head's output unit (m). Adam moves each weight by about lr a
# step, so an unscaled head could move a vertex by up to hidden * lr a step
# (13 cm at 128 and 1e-3); in centimetres, about a millimetre.
RESIDUAL_SCALE = 0.01


@dataclass(frozen=True)
class ParserInput:
    """What any parser reads (`parse(inputs)`, the same for the garment,
    body and FC networks); each takes the parts it needs.

    Attributes:
        registration: (B, V, 3) the clothed single-mesh registration.
        betas: (B, S), pose: (B, J, 3), trans: (B, 3) the body (the FC
            baseline poses its template on it); None where not known.
        smooth_body: (B, V, 3) `M(β̂, θ̂, 0)` (the body network's).
        skin: (B, V) bool, the vertices no worn garment covers (the body
            network's).
    """

    registration: torch.Tensor
    betas: torch.Tensor | None = None
    pose: torch.Tensor | None = None
    trans: torch.Tensor | None = None
    smooth_body: torch.Tensor | None = None
    skin: torch.Tensor | None = None


@dataclass
class ParserOutput:
    """Attributes:
    vertices: (B, m, 3) the parsed layer, `W M`.
    weights: (B, m, K) the rows of `W` over each neighbourhood (the body
        network's last slot is the smooth body vertex).
    soft_vertices: (B, m, 3) `S M`, the softmax branch alone; training
        supervises it too, so it learns before it is blended into `W`.
    offsets: (B, m, 3) the residual `r` added to both (ParserNet with
        `residual`), else None.
    """

    vertices: torch.Tensor
    weights: torch.Tensor
    soft_vertices: torch.Tensor
    offsets: torch.Tensor | None = None


class NeighbourhoodParser(nn.Module):
    """What the garment and the body networks share: each output vertex a
    convex combination `W` of its neighbourhood's source vertices, `W`
    started at a cut-out `prior` and predicted by the "local" or "dense"
    architecture (see the module docstring). Subclasses say what the
    neighbourhoods, the cut-out and the sources are.

    Args:
        body: the body model the registrations are in.
        garment_class: what it parses (a class, or "body").
        neighbours: (m, K) each output vertex's source indices.
        prior: (m, K) the cut-out weights over them (rows sum to 1).
        rest_positions: (m, 3) each output vertex's rest position.
        skin_inputs: per-vertex inputs beyond positions and normals.
        arch, hidden, code, readout_rank, global_points: as for `ParserNet`.
    """

    def __init__(
        self,
        body: BodyModel,
        garment_class: str,
        neighbours: NDArray[np.int64],
        prior: NDArray[np.float64],
        rest_positions: NDArray[np.float64],
        skin_inputs: int,
        arch: Literal["local", "dense"],
        k: int,
        hidden: int,
        code: int,
        readout_rank: int,
        global_points: int,
        residual: bool = False,
    ) -> None:
        super().__init__()
        if arch not in ("local", "dense"):
            raise ValueError(f"arch: expected 'local' or 'dense', got {arch!r}")
        if residual and arch != "local":
            raise ValueError("residual: only the 'local' architecture has a residual head")
        self.residual = residual
        self.arch = arch
        self.k = k
        self.garment_class = garment_class
        self.num_body_vertices = body.num_vertices
        count = len(neighbours)
        self.num_vertices = count
        rest = body.template.detach().cpu().double().numpy()
        self.register_buffer("faces", body.faces.detach().cpu().long())
        self.register_buffer("neighbours", torch.from_numpy(neighbours.astype(np.int64)))
        self.register_buffer("prior", torch.tensor(prior, dtype=torch.float32))
        self.register_buffer(
            "log_prior", torch.tensor(np.log(prior + SOFT_FLOOR), dtype=torch.float32)
        )
        self.register_buffer("mix", torch.zeros(()))
        self.register_buffer("rest_positions", torch.tensor(rest_positions, dtype=torch.float32))
        self.register_buffer(
            "global_ids", torch.from_numpy(farthest_points(rest, min(global_points, len(rest))))
        )
        slots = neighbours.shape[1]
        if arch == "local":
            self.global_code = nn.Sequential(
                nn.Linear(6 * len(self.global_ids), 128), nn.ReLU(), nn.Linear(128, code)
            )
            # What one network shared by every vertex cannot say: each
            # vertex's own preference among its neighbours (the dense
            # network's last-layer bias), and its own reading of the code
            # (that layer's weights, at low rank). Zero, so the start is
            # unchanged.
            self.vertex_logits = nn.Parameter(torch.zeros(count, slots))
            self.readout_rank = readout_rank
            if readout_rank:
                self.vertex_readout = nn.Parameter(torch.zeros(count, slots, readout_rank))
                self.readout_code = nn.Linear(code, readout_rank)
            self.net = nn.Sequential(
                nn.Linear(6 * slots + 3 + code + skin_inputs, hidden),
                nn.ReLU(),
                nn.Linear(hidden, hidden),
                nn.ReLU(),
                zero_linear(hidden, slots),
            )
            if residual:
                # Reads the shared network's last hidden layer; zero, so the
                # start is the cut-out still.
                self.residual_head = zero_linear(hidden, 3)
        else:
            self.net = nn.Sequential(
                nn.Linear((6 + skin_inputs) * body.num_vertices, hidden),
                nn.ReLU(),
                nn.Linear(hidden, hidden),
                nn.ReLU(),
                zero_linear(hidden, count * slots),
            )

    # Set by training, so shipped with the weights (sizer.models.pretrained).
    learned_buffers: ClassVar[tuple[str, ...]] = ("mix",)
    faces: torch.Tensor
    neighbours: torch.Tensor
    prior: torch.Tensor
    log_prior: torch.Tensor
    rest_positions: torch.Tensor
    global_ids: torch.Tensor
    mix: torch.Tensor

    def parse(self, inputs: ParserInput) -> torch.Tensor:
        """The parsed layer (B, m, 3) of `inputs` (each subclass reads what it needs)."""
        raise NotImplementedError

    def _normals(self, registration: torch.Tensor, normals: torch.Tensor | None) -> torch.Tensor:
        """`normals`, or those of `registration` (B, V, 3) once its shape is checked."""
        expected = (self.num_body_vertices, 3)
        if registration.ndim != 3 or tuple(registration.shape[1:]) != expected:
            raise ValueError(
                f"registration: expected (B, {self.num_body_vertices}, 3) for this body model, "
                f"got {tuple(registration.shape)}"
            )
        return torch_vertex_normals(registration, self.faces) if normals is None else normals

    def _parse(
        self,
        registration: torch.Tensor,
        normals: torch.Tensor,
        sources: torch.Tensor,
        source_normals: torch.Tensor,
        prior: torch.Tensor,
        log_prior: torch.Tensor,
        extra: list[torch.Tensor],
    ) -> ParserOutput:
        """`W` over `sources` (B, n, 3) from the registration's features;
        `prior`, `log_prior` (B or 1, m, K) the cut-out, `extra` more
        per-vertex inputs (B, V, e)."""
        batch = registration.shape[0]
        centre = registration.mean(dim=1, keepdim=True)  # (B, 1, 3)
        offsets: torch.Tensor | None = None
        if self.arch == "local":
            gathered = sources[:, self.neighbours]  # (B, m, K, 3)
            cutout = (prior[..., None] * gathered).sum(dim=2)  # (B, m, 3)
            local = torch.cat(
                [gathered - cutout[:, :, None], source_normals[:, self.neighbours]], dim=-1
            ).flatten(2)  # (B, m, 6K)
            picked = torch.cat(
                [registration[:, self.global_ids] - centre, normals[:, self.global_ids]], dim=-1
            ).flatten(1)  # (B, 6N)
            code = self.global_code(picked)  # (B, C)
            features = torch.cat(
                [
                    local,
                    self.rest_positions.expand(batch, -1, -1),
                    code[:, None].expand(-1, self.num_vertices, -1),
                    *extra,
                ],
                dim=-1,
            )
            own = self.vertex_logits.expand(batch, -1, -1)  # (B, m, K)
            if self.readout_rank:
                own = own + torch.einsum(
                    "mkr,br->bmk", self.vertex_readout, self.readout_code(code)
                )
            last_hidden = self.net[:-1](features)  # (B, m, H)
            logits = self.net[-1](last_hidden) + VERTEX_LOGIT_SCALE * own  # (B, m, K)
            if self.residual:
                offsets = RESIDUAL_SCALE * self.residual_head(last_hidden)  # (B, m, 3)
        else:
            flat = torch.cat([registration - centre, normals, *extra], dim=-1).flatten(1)
            # (B, 6V), the body network's (B, 7V)
            logits = self.net(flat).reshape(batch, self.num_vertices, -1)  # (B, m, K)
        soft = torch.softmax(logits + log_prior, dim=-1)
        weights = (1.0 - self.mix) * prior + self.mix * soft
        sources = sources.to(weights.dtype)
        vertices = torch_gather_sum(weights, self.neighbours, sources)
        soft_vertices = torch_gather_sum(soft, self.neighbours, sources)
        if offsets is not None:
            vertices = vertices + offsets
            soft_vertices = soft_vertices + offsets
        return ParserOutput(
            vertices=vertices, weights=weights, soft_vertices=soft_vertices, offsets=offsets
        )


class ParserNet(NeighbourhoodParser):
    """`f^g`: one garment class's layer (`template`) from the registration.

    Args:
        body: the body model the registrations are in.
        template: the garment's template on `body`.
        arch: "local" (scalable, default) or "dense" (paper-faithful).
        k: neighbourhood size |𝒩_i| (paper: 50).
        hidden: width of the hidden layers.
        code: width of the local network's global code.
        readout_rank: rank of the local network's per-vertex readout of the
            code (0: none).
        global_points: how many evenly spread vertices the global code reads.
        residual: add a per-vertex offset `r` read from the shared network's
            last hidden layer ("local" only), `G = W M + r`, so the layer
            can reach cloth that no input vertex lies near (a sleeve or
            hem hanging past the body, a skirt between the legs).
    """

    def __init__(
        self,
        body: BodyModel,
        template: GarmentTemplate,
        arch: Literal["local", "dense"] = "local",
        k: int = NEIGHBOURHOOD,
        hidden: int = 128,
        code: int = 64,
        readout_rank: int = 2,
        global_points: int = GLOBAL_POINTS,
        residual: bool = False,
    ) -> None:
        template.check_body(body)
        rest = body.template.detach().cpu().double().numpy()
        faces = body.faces.detach().cpu().numpy()
        if k <= template.neighbourhoods.shape[1]:
            neighbours = template.neighbourhoods[:, :k]
        else:
            neighbours = geodesic_knn(rest, faces, template.anchors, k).indices
        prior = np.zeros(neighbours.shape)
        for corner in range(3):
            hit = neighbours == template.body_indices[:, corner : corner + 1]
            prior += hit * template.body_barycentric[:, corner : corner + 1]
        missing = np.abs(prior.sum(axis=1) - 1.0) > 1e-6
        if missing.any():
            raise ValueError(
                f"{template.name}: k={k} neighbourhoods miss the cut-out support of "
                f"{int(missing.sum())} vertices; use a larger k"
            )
        rest_positions = (
            np.einsum("mk,mkc->mc", template.body_barycentric, rest[template.body_indices])
            + template.rest_offsets
        )
        super().__init__(
            body,
            template.name,
            neighbours,
            prior,
            rest_positions,
            0,
            arch,
            k,
            hidden,
            code,
            readout_rank,
            global_points,
            residual,
        )

    def forward(
        self, registration: torch.Tensor, normals: torch.Tensor | None = None
    ) -> ParserOutput:
        """Parse `registration` (B, V, 3) `M`; `normals` (B, V, 3) its
        vertex normals (computed when None)."""
        normals = self._normals(registration, normals)
        prior, log_prior = self.prior[None], self.log_prior[None]  # (1, m, K)
        return self._parse(registration, normals, registration, normals, prior, log_prior, [])

    def parse(self, inputs: ParserInput) -> torch.Tensor:
        """The garment layer (B, m, 3) of `inputs.registration`."""
        out: ParserOutput = self(inputs.registration)
        return out.vertices
