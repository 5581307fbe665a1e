import numpy as np
import pytest
import torch
from scipy.interpolate import CubicHermiteSpline, interp1d

from rgb_warp import spline


def _fd_slopes(t, y):
    secant = np.diff(y, axis=0) / np.diff(t)[:, None]
    m = np.empty_like(y)
    m[0], m[-1] = secant[0], secant[-1]
    m[1:-1] = 0.5 * (secant[:-1] + secant[1:])
    return m


@pytest.mark.parametrize("H,T", [(2, 10), (3, 10), (4, 7), (5, 13)])  # T not a multiple of H included
def test_against_scipy(H, T):
    rng = np.random.default_rng(H * 100 + T)
    t_knots = np.linspace(0.0, 0.002 * (T - 1), H)  # knots spanning the queried steps
    t_query = np.arange(T) * 0.002
    knots = rng.normal(size=(6, H, 4))  # N=6 samples, J=4 joints
    kt, qt = torch.tensor(t_knots), torch.tensor(t_query)
    for kind in spline.KINDS:
        W = spline.interpolation_matrix(kt, qt, kind)
        dense = spline.interpolate(torch.tensor(knots), W).numpy()
        assert dense.shape == (6, T, 4)
        for n in range(6):
            y = knots[n]
            if kind == "zero":
                ref = interp1d(t_knots, y, kind="previous", axis=0)(t_query)
            elif kind == "linear":
                ref = interp1d(t_knots, y, kind="linear", axis=0)(t_query)
            else:
                ref = CubicHermiteSpline(t_knots, y, _fd_slopes(t_knots, y), axis=0)(t_query)
            np.testing.assert_allclose(dense[n], ref, atol=1e-12)


def test_interpolates_knots_and_reproduces_lines():
    kt = torch.linspace(0, 1, 4, dtype=torch.float64)
    W = spline.interpolation_matrix(kt, kt, "cubic")
    torch.testing.assert_close(W, torch.eye(4, dtype=torch.float64))
    line = (2.0 * kt - 1.0)[:, None]
    q = torch.linspace(0, 1, 17, dtype=torch.float64)
    out = spline.interpolate(line, spline.interpolation_matrix(kt, q, "cubic"))
    torch.testing.assert_close(out[:, 0], 2.0 * q - 1.0)


def test_single_knot_is_constant_and_two_knot_cubic_is_linear():
    kt1 = spline.knot_times(0.02, 1)
    q = torch.arange(10, dtype=torch.float64) * 0.002
    for kind in spline.KINDS:
        assert torch.all(spline.interpolation_matrix(kt1, q, kind) == 1.0)
    kt2 = spline.knot_times(0.02, 2)
    torch.testing.assert_close(
        spline.interpolation_matrix(kt2, q, "cubic"), spline.interpolation_matrix(kt2, q, "linear")
    )


def test_queries_outside_the_knots_are_clamped():
    kt = torch.tensor([0.0, 1.0], dtype=torch.float64)
    W = spline.interpolation_matrix(kt, torch.tensor([-1.0, 2.0], dtype=torch.float64), "cubic")
    torch.testing.assert_close(W, torch.tensor([[1.0, 0.0], [0.0, 1.0]], dtype=torch.float64))


def test_bad_arguments():
    with pytest.raises(ValueError, match="unknown interpolation"):
        spline.interpolation_matrix(torch.zeros(2), torch.zeros(3), "quintic")
    with pytest.raises(ValueError, match="strictly increasing"):
        spline.interpolation_matrix(torch.tensor([0.0, 0.0]), torch.zeros(3))
