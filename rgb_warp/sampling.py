"""Sampling distributions of knot noise around the planner's mean (the seam for new distributions)."""
from __future__ import annotations

import torch

NOISE_KINDS = ("mirrored", "independent")


class GaussianKnotSampler:
    """eps ~ N(0, diag(sigma^2)) per knot and joint, [N, H, J]; sample 0 is the un-perturbed mean.

    noise 'mirrored' (antithetic sampling): samples 1..N-1 come in pairs +e, -e. A pair whose two costs are equal
    adds nothing to the weighted update, so directions the cost does not care about no longer leave a random
    jitter (of size sigma / sqrt(ESS)) on the executed targets; 'independent' draws every sample (the paper's).

    A sampler is any callable ``(mean [H, J]) -> eps [N, H, J]`` that keeps sample 0 at zero (the nominal: the
    prior, or the warm-started plan) and draws from ``generator`` (so a captured CUDA graph advances it).
    This one is also ``batched``: given E generators (a batch of E episodes) it takes means [E, H, J] and gives
    [E, N, H, J], episode e's noise drawn from generator e exactly as a planner of that episode alone would."""

    batched = True

    def __init__(self, sigma: torch.Tensor, num_samples: int, generator: torch.Generator | list[torch.Generator],
                 ess_target: float = 0.0, rate: float = 0.05, min_scale: float = 0.1, noise: str = "independent"):
        if noise not in NOISE_KINDS:
            raise ValueError(f"noise must be one of {NOISE_KINDS}, got {noise!r}")
        self.sigma = sigma  # [J] 0 for joints that are not sampled
        self.num_samples = num_samples
        self.noise = noise
        self.generators = list(generator) if isinstance(generator, (list, tuple)) else [generator]
        self.generator = self.generators[0]
        # adaptive noise (ess_target > 0, a sample count): after each plan sigma is scaled by
        # (ESS / target)^rate, within [min_scale, 1] x the configured sigma. Where the sampled costs spread much
        # more than the temperature (a large task error, a push, a prior that the noise shakes) the weights turn
        # greedy (ESS -> 1) and the update is one violent sample; a smaller sigma brings the spread back to the
        # temperature's scale, and the update back to a gentle weighted average.
        self.ess_target, self.rate, self.min_scale = ess_target, rate, min_scale
        self.scale = torch.ones(len(self.generators), device=sigma.device)  # one per episode

    def reset(self) -> None:
        self.scale.fill_(1.0)

    def __call__(self, mean: torch.Tensor) -> torch.Tensor:
        # not clipped: clipping mean + eps at the joint limits would make the noise's average point away from the
        # limits, and the update would drift with it even when all costs are equal (measured: the walk lost 2 %
        # of its speed); the planner clips the knots a rollout executes
        batch = mean.ndim == 3
        means = mean if batch else mean[None]
        if len(means) != len(self.generators):
            raise ValueError(f"{len(means)} means for a sampler with {len(self.generators)} noise streams")
        eps = torch.stack([self._draw(m, g) for m, g in zip(means, self.generators)]) * self.sigma
        if self.ess_target > 0:
            eps = eps * self.scale[:, None, None, None]
        eps[:, 0] = 0.0
        return eps if batch else eps[0]

    def _draw(self, mean: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        """[N, H, J] standard normal draws of one episode (row 0: the nominal's place)."""
        if self.noise == "independent":
            return torch.randn((self.num_samples, *mean.shape), generator=generator, device=mean.device)
        half = torch.randn((self.num_samples // 2, *mean.shape), generator=generator, device=mean.device)
        nominal = torch.zeros((1, *mean.shape), device=mean.device)
        return torch.cat([nominal, half, -half])[:self.num_samples]  # even N: one +e is left unpaired

    def adapt(self, ess: torch.Tensor) -> None:
        """In place on the device (no host sync: it runs inside a captured plan); ess: [E] (or a scalar)."""
        if self.ess_target > 0:
            factor = (ess.clamp_min(1.0) / self.ess_target) ** self.rate
            self.scale.copy_((self.scale * factor).clamp(self.min_scale, 1.0))
