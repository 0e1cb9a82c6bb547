"""`BodyModel`: an `nn.Module` that holds a body model's arrays as buffers and
evaluates eqs. 1-2 with the functions of `sizer.body.lbs`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from sizer.body.data import REGIONS, BodyModelData
from sizer.body.lbs import SkinnedBody, skin_body

__all__ = ["BodyModel", "BodyOutput"]


@dataclass(frozen=True)
class BodyOutput:
    """Attributes:
    vertices: (B, V, 3) posed surface, translation applied.
    joints: (B, J, 3) posed joints, translation applied.
    """

    vertices: torch.Tensor
    joints: torch.Tensor


class BodyModel(nn.Module):
    """`M(β, θ, D)`: shape, pose correctives, offsets, skinning, translation.

    Args:
        data: the model's arrays (see `sizer.body.load`).
        dtype: float32 (default) or float64; move with `.to(device)`.

    Call with any of `betas (B, num_betas)`, `pose (B, J, 3)` axis-angle
    (or `(B, 3 J)`), `trans (B, 3)`, `offsets (B, V, 3)`; the ones left out
    are zero, and the batch size comes from those given (1 if none).
    """

    template: torch.Tensor
    shapedirs: torch.Tensor
    posedirs: torch.Tensor | None
    joint_regressor: torch.Tensor
    weights: torch.Tensor
    parents: torch.Tensor
    faces: torch.Tensor
    region_labels: torch.Tensor
    betas_std: torch.Tensor

    def __init__(self, data: BodyModelData, dtype: torch.dtype = torch.float32) -> None:
        super().__init__()
        self.data = data
        self.register_buffer("template", torch.tensor(data.template, dtype=dtype))
        self.register_buffer("shapedirs", torch.tensor(data.shapedirs, dtype=dtype))
        posedirs = None if data.posedirs is None else torch.tensor(data.posedirs, dtype=dtype)
        self.register_buffer("posedirs", posedirs)
        self.register_buffer("joint_regressor", torch.tensor(data.joint_regressor, dtype=dtype))
        self.register_buffer("weights", torch.tensor(data.weights, dtype=dtype))
        self.register_buffer("parents", torch.tensor(data.parents, dtype=torch.long))
        self.register_buffer("faces", torch.tensor(data.faces, dtype=torch.long))
        self.register_buffer("region_labels", torch.tensor(data.region_labels, dtype=torch.long))
        # sigma_i (the one σ_β: sampling and eq. 5's shape loss use it): the
        # norm of each shape direction over all vertex coordinates,
        # i.e. the PCA standard deviation when directions are sigma-scaled
        # orthonormal components (SMPL's and the default model's are).
        norms = np.linalg.norm(data.shapedirs.reshape(-1, data.num_betas), axis=0)
        self.register_buffer("betas_std", torch.tensor(norms, dtype=dtype))

    @property
    def num_betas(self) -> int:
        return int(self.shapedirs.shape[2])

    @property
    def num_joints(self) -> int:
        return int(self.parents.shape[0])

    @property
    def num_vertices(self) -> int:
        return int(self.template.shape[0])

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.data.joint_names

    @property
    def region_names(self) -> tuple[str, ...]:
        return REGIONS

    def sample_betas(self, n: int, seed: int = 0) -> torch.Tensor:
        """`n` shape vectors (n, num_betas) from the model's shape distribution
        (for SMPL files, the standard normal its β are normalised to)."""
        rng = np.random.default_rng(seed)
        # By the Cholesky factor, which is unique, not numpy's default SVD:
        # the default body's covariance is the identity up to rounding, whose
        # singular vectors can be any rotation, picked by that rounding and by
        # the CPU's LAPACK kernels, so one seed gave other bodies (other
        # datasets, another demo subject) on other machines.
        samples = rng.multivariate_normal(
            self.data.betas_mean, self.data.betas_cov, size=n, method="cholesky"
        )
        return torch.tensor(samples, dtype=self.template.dtype, device=self.template.device)

    def forward(
        self,
        betas: torch.Tensor | None = None,
        pose: torch.Tensor | None = None,
        trans: torch.Tensor | None = None,
        offsets: torch.Tensor | None = None,
    ) -> BodyOutput:
        body = self.skin(betas, pose, trans, offsets)
        return BodyOutput(body.vertices, body.joints)

    def skin(
        self,
        betas: torch.Tensor | None = None,
        pose: torch.Tensor | None = None,
        trans: torch.Tensor | None = None,
        offsets: torch.Tensor | None = None,
        batch_of: tuple[torch.Tensor | None, ...] = (),
    ) -> SkinnedBody:
        """`forward` with everything `skin_body` knows (rest vertices and
        joint transforms too). Left-out inputs are zero; the batch size comes
        from the given inputs and from any tensors in `batch_of` (checked by
        the caller), which must all agree."""
        batch = self._batch_size(betas, pose, trans, offsets, *batch_of)
        dtype, device = self.template.dtype, self.template.device
        if betas is None:
            betas = torch.zeros(batch, self.num_betas, dtype=dtype, device=device)
        if pose is None:
            pose = torch.zeros(batch, self.num_joints, 3, dtype=dtype, device=device)
        if trans is None:
            trans = torch.zeros(batch, 3, dtype=dtype, device=device)
        self._check(betas, "betas", (batch, self.num_betas))
        if pose.dim() == 2:
            self._check(pose, "pose", (batch, 3 * self.num_joints))
            pose = pose.reshape(batch, self.num_joints, 3)
        self._check(pose, "pose", (batch, self.num_joints, 3))
        self._check(trans, "trans", (batch, 3))
        if offsets is not None:
            self._check(offsets, "offsets", (batch, self.num_vertices, 3))
        return skin_body(
            self.template,
            self.shapedirs,
            self.posedirs,
            self.joint_regressor,
            self.weights,
            self.parents,
            betas.to(dtype=dtype, device=device),
            pose.to(dtype=dtype, device=device),
            trans.to(dtype=dtype, device=device),
            None if offsets is None else offsets.to(dtype=dtype, device=device),
        )

    @staticmethod
    def _batch_size(*inputs: torch.Tensor | None) -> int:
        sizes = {int(x.shape[0]) for x in inputs if x is not None and x.dim() > 0}
        if len(sizes) > 1:
            raise ValueError(f"inputs disagree on the batch size: {sorted(sizes)}")
        return sizes.pop() if sizes else 1

    @staticmethod
    def _check(tensor: torch.Tensor, name: str, shape: tuple[int, ...]) -> None:
        if tuple(tensor.shape) != shape:
            raise ValueError(f"{name}: expected shape {shape}, got {tuple(tensor.shape)}")
