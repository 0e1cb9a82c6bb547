"""SizerNet (paper Sec. 4.3, eq. 7): a garment in one size to the same
garment on the same body in another size.

The encoder reads the input garment as its offsets `D_in` from the
body-fitted template (`garment_offsets`, i.e. in rest space) next to each
vertex's template position and normal, through a network shared by the vertices and
a max-pool, to the code `x_gar` (d = 30). The decoder is also shared by
the vertices: from `(β, x_gar, δ_in, δ_out)` and the vertex's template
position and normal it predicts the change of offsets, with a skip connection from the
encoder's per-vertex features (so the input's wrinkles need not pass
through 30 numbers). Output: `G(β, θ, D_in + ΔD)` (eq. 3). The last layer
starts at zero, so an untrained SizerNet returns its input garment (with
`size_prior`: the input plus the mean change between the sizes).

With `size_prior`, the network also holds the training data's mean offsets
of each size, paired so that their differences are the same wearer's mean
change (`size_means` (4, m, 3), set by training) and starts from the
other size's mean plus a learned share (`kept_deviation`, 1 at the start)
of the input's deviation from its own size's mean; the decoder reads both
sizes' means and that deviation. On sewn
garments the folds of two sizes differ at random (the same cloth falls
another way), so the best resizing keeps only part of the input's
deviation from the typical garment: per-vertex inputs cannot tell a fold
from the wearer's shape, the deviation from the mean can.

Sharing the networks across vertices keeps SizerNet small (tens of
thousands of parameters) and independent of the template's resolution; a
flattened fully connected encoder would need `3 m · hidden` weights per
layer for m ≈ 5,000.
"""

from __future__ import annotations

import torch
from torch import nn

from sizer.body import BodyModel
from sizer.garments import GarmentFrame, GarmentTemplate, garment_frame, garment_vertices
from sizer.geometry.differentiable import torch_vertex_normals
from sizer.models.features import size_one_hot, zero_linear
from sizer.sizes import SIZES

__all__ = ["SizerNet"]


class SizerNet(nn.Module):
    """Args:
    body: the body model.
    template: the garment class's template on `body`.
    latent_dim: d, the size of `x_gar` (paper: 30).
    hidden: width of the per-vertex layers.
    size_prior: start from the training data's mean change between the
        sizes and read each size's mean garment (`size_means`, set by
        training with `set_size_means`).
    """

    def __init__(
        self,
        body: BodyModel,
        template: GarmentTemplate,
        latent_dim: int = 30,
        hidden: int = 128,
        size_prior: bool = False,
    ) -> None:
        super().__init__()
        template.check_body(body)
        # Kept out of the module tree: the body model is shared, not trained.
        self._body = body
        self.template = template
        self.garment_class = template.name
        self.num_vertices = template.num_vertices
        self.num_betas = body.num_betas
        # The training data's typical fits ("mean_offsets" (4, m, 3) per
        # size in the rest frame, "mean_gap_mm" (4,)); shipped weights
        # carry them (see sizer.models.pretrained), for recommending sizes.
        self.typical: dict[str, torch.Tensor] = {}
        with torch.no_grad():
            rest = garment_vertices(body, template)[None, 0].float()
            faces = torch.from_numpy(template.faces)
            # Where each vertex is on the template and which way is out:
            # growing a size is mostly a move along the normals.
            frame = torch.cat([rest, torch_vertex_normals(rest, faces)], dim=-1)[0]  # (m, 6)
        self.register_buffer("rest_frame", frame)
        self.size_prior = size_prior
        # Per-vertex inputs the prior adds: both sizes' means and the
        # input's deviation from its size's mean.
        prior_inputs = 9 if size_prior else 0
        if size_prior:
            self.register_buffer("size_means", torch.zeros(len(SIZES), self.num_vertices, 3))
            # How much of the input's deviation from its size's mean carries
            # over to the other size (1 at the start: all of it).
            self.kept_deviation = nn.Parameter(torch.ones(()))
        self.encoder_points = nn.Sequential(
            nn.Linear(9, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU()
        )
        self.encoder_code = nn.Linear(hidden, latent_dim)
        self.decoder = nn.Sequential(
            nn.Linear(6 + prior_inputs + latent_dim + body.num_betas + 8 + hidden, hidden),
            nn.ReLU(),
            nn.Linear(hidden, hidden),
            nn.ReLU(),
            zero_linear(hidden, 3),
        )

    rest_frame: torch.Tensor
    size_means: torch.Tensor

    @property
    def learned_buffers(self) -> tuple[str, ...]:
        """Set by training, so shipped with the weights (`sizer.models.pretrained`)."""
        return ("size_means",) if self.size_prior else ()

    def set_size_means(self, means: torch.Tensor) -> None:
        """Set `size_means` (4, m, 3): rest-frame offsets `D` of each size
        whose differences are the training data's mean change between
        sizes on the same wearer (`sizer.training.export.size_means`)."""
        if not self.size_prior:
            raise ValueError("set_size_means: this SizerNet was built without size_prior")
        if tuple(means.shape) != tuple(self.size_means.shape):
            raise ValueError(
                f"size means: expected {tuple(self.size_means.shape)}, got {tuple(means.shape)}"
            )
        self.size_means.copy_(means)

    def forward(
        self,
        garment: torch.Tensor,
        betas: torch.Tensor,
        size_in: torch.Tensor,
        size_out: torch.Tensor,
        pose: torch.Tensor | None = None,
        trans: torch.Tensor | None = None,
        frame: GarmentFrame | None = None,
    ) -> torch.Tensor:
        """Resize `garment` (B, m, 3) on the body `betas` (B, S) from
        `size_in` to `size_out` ((B,) indices into ("S", "M", "L", "XL"));
        `pose` (B, J, 3) and `trans` (B, 3) default to zero. `frame`, the
        template's frame on that body (batch B or 1), saves skinning it
        again when the caller has it. Returns (B, m, 3)."""
        if garment.ndim != 3 or tuple(garment.shape[1:]) != (self.num_vertices, 3):
            raise ValueError(
                f"garment: expected (B, {self.num_vertices}, 3) for the {self.garment_class} "
                f"template, got {tuple(garment.shape)}"
            )
        batch = garment.shape[0]
        if betas.shape != (batch, self.num_betas):
            raise ValueError(
                f"betas: expected ({batch}, {self.num_betas}), got {tuple(betas.shape)}"
            )
        for name, sizes in (("size_in", size_in), ("size_out", size_out)):
            if sizes.shape != (batch,):
                raise ValueError(f"{name}: expected ({batch},), got {tuple(sizes.shape)}")
        if frame is None:
            frame = garment_frame(self._body, self.template, betas, pose, trans, garment)
        else:
            frame = frame.expand(batch)
        offsets_in = frame.unpose(garment).to(garment.dtype)  # (B, m, 3)
        positions = self.rest_frame.to(garment).expand(batch, -1, -1)  # (B, m, 6)
        local = self.encoder_points(torch.cat([offsets_in, positions], dim=-1))  # (B, m, H)
        start, per_vertex = offsets_in, positions
        if self.size_prior:
            means = self.size_means.to(garment)
            mean_in, mean_out = means[size_in], means[size_out]  # (B, m, 3) each
            start = mean_out + self.kept_deviation * (offsets_in - mean_in)
            per_vertex = torch.cat([positions, mean_in, mean_out, offsets_in - mean_in], dim=-1)
        code = self.encoder_code(local.amax(dim=1))  # (B, d)
        sizes = torch.cat([size_one_hot(size_in), size_one_hot(size_out)], dim=-1).to(garment)
        conditions = torch.cat([code, betas.to(garment), sizes], dim=-1)  # (B, d + S + 8)
        decoded = self.decoder(
            torch.cat(
                [per_vertex, conditions[:, None].expand(-1, self.num_vertices, -1), local], dim=-1
            )
        )  # (B, m, 3)
        return frame.pose(start + decoded).to(garment.dtype)
