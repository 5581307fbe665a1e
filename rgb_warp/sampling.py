"""Sampling distributions of knot noise around the planner's mean (the seam for new distributions)."""
from __future__ import annotations

import torch


class GaussianKnotSampler:
    """eps ~ N(0, diag(sigma^2)) per knot and joint, [N, H, J]; sample 0 is the un-perturbed mean.

    A sampler is any callable ``(mean [H, J]) -> eps [N, H, J]`` that keeps sample 0 at zero (the nominal: the
    prior, or the warm-started plan) and draws from ``generator`` (so a captured CUDA graph advances it)."""

    def __init__(self, sigma: torch.Tensor, num_samples: int, generator: torch.Generator):
        self.sigma = sigma  # [J] 0 for joints that are not sampled
        self.num_samples = num_samples
        self.generator = generator

    def __call__(self, mean: torch.Tensor) -> torch.Tensor:
        # not clipped: clipping mean + eps at the joint limits would make the noise's average point away from the
        # limits, and the update would drift with it even when all costs are equal (measured: the walk lost 2 %
        # of its speed); the planner clips the knots a rollout executes
        H, J = mean.shape
        eps = torch.randn((self.num_samples, H, J), generator=self.generator, device=mean.device) * self.sigma
        eps[0] = 0.0
        return eps
