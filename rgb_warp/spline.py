"""Knot interpolation (zero / linear / cubic), batched in torch.

All three are linear in the knots, so interpolation is one matrix W [T, H] applied to knots [N, H, J]:
U = W @ z. W is built once per (knot times, query times, kind), which keeps the planning step a single
fixed-shape einsum (graph-capturable, any device).
Cubic is a Hermite spline with finite-difference slopes (as MJPC's): interior slope = mean of the two
one-sided slopes, end slopes one-sided. With two knots it equals linear.
"""
from __future__ import annotations

import torch

KINDS = ("zero", "linear", "cubic")


def _slopes(knot_times: torch.Tensor, values: torch.Tensor) -> torch.Tensor:
    """Finite-difference slopes at the knots; values [H, K]."""
    h = knot_times.shape[0]
    if h == 1:
        return torch.zeros_like(values)
    secant = (values[1:] - values[:-1]) / (knot_times[1:] - knot_times[:-1])[:, None]
    slopes = torch.empty_like(values)
    slopes[0], slopes[-1] = secant[0], secant[-1]
    if h > 2:
        slopes[1:-1] = 0.5 * (secant[:-1] + secant[1:])
    return slopes


def _interpolate(knot_times: torch.Tensor, values: torch.Tensor, query: torch.Tensor, kind: str) -> torch.Tensor:
    """Interpolate values [H, K] at query times [T] -> [T, K]; queries outside the knots are clamped."""
    h = knot_times.shape[0]
    if h == 1:
        return values[:1].expand(query.shape[0], -1).clone()
    q = query.clamp(knot_times[0], knot_times[-1])
    i = (torch.searchsorted(knot_times, q, right=True) - 1).clamp(0, h - 2)
    t0, t1 = knot_times[i], knot_times[i + 1]
    width = t1 - t0
    u = ((q - t0) / width)[:, None]
    p0, p1 = values[i], values[i + 1]
    if kind == "zero":
        return torch.where(u >= 1.0, p1, p0)
    if kind == "linear":
        return p0 + u * (p1 - p0)
    m = _slopes(knot_times, values)
    m0, m1 = m[i] * width[:, None], m[i + 1] * width[:, None]
    u2, u3 = u * u, u * u * u
    return (2 * u3 - 3 * u2 + 1) * p0 + (u3 - 2 * u2 + u) * m0 + (-2 * u3 + 3 * u2) * p1 + (u3 - u2) * m1


def interpolation_matrix(knot_times: torch.Tensor, query_times: torch.Tensor, kind: str = "cubic") -> torch.Tensor:
    """W [T, H] with interpolate(z)[t] = sum_h W[t, h] z[h]."""
    if kind not in KINDS:
        raise ValueError(f"unknown interpolation {kind!r}; choose from {KINDS}")
    if knot_times.ndim != 1 or knot_times.shape[0] < 1:
        raise ValueError("knot_times must be a non-empty 1-D tensor")
    if knot_times.shape[0] > 1 and not bool(torch.all(knot_times[1:] > knot_times[:-1])):
        raise ValueError("knot_times must be strictly increasing")
    eye = torch.eye(knot_times.shape[0], dtype=knot_times.dtype, device=knot_times.device)
    return _interpolate(knot_times, eye, query_times, kind)


def interpolate(knots: torch.Tensor, W: torch.Tensor) -> torch.Tensor:
    """knots [..., H, J] -> dense [..., T, J]."""
    return torch.einsum("th,...hj->...tj", W, knots)


def knot_times(horizon: float, num_knots: int, dtype=torch.float64, device=None) -> torch.Tensor:
    """Knots evenly over [0, horizon]; a single knot sits at 0 (a constant plan)."""
    if num_knots == 1:
        return torch.zeros(1, dtype=dtype, device=device)
    return torch.linspace(0.0, horizon, num_knots, dtype=dtype, device=device)
