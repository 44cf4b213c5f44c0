"""Message-norm analysis (X10) on synthetic episodes with a known answer."""

import numpy as np
import pytest

from marine_rl.analysis.messages import analyse


def _episodes(E=8, T=21, speed=2.0):
    # ship 0 from x = -20 m, ship 1 from x = +20 m, closing at 2 m/step each: they meet at
    # step 10 at x = 0 (offset per episode in y). Before the meeting each sends a message whose
    # norm is 0.02 * its distance to the meeting point; afterwards [1, -1, 1] (norm √3).
    t = np.arange(T)
    x0 = -20.0 + speed * t
    offset = np.arange(E)[:, None] * 5.0
    position = np.zeros((E, T, 2, 2))
    position[:, :, 0, 0], position[:, :, 1, 0] = x0, -x0
    position[..., 1] = offset[..., None]
    dist = np.abs(x0)  # both ships, to P = (0, offset)
    message = np.zeros((E, T, 2, 3))
    message[..., 0] = 0.02 * dist[None, :, None]
    message[:, 11:] = np.array([1.0, -1.0, 1.0])
    valid = np.ones((E, T), bool)
    valid[0, 18:] = False  # one episode ended early
    return message, position, valid


def test_regression_grid_and_saturation_recover_the_construction():
    out = analyse(*_episodes())
    reg = out["regression_before_meeting"]
    assert reg["slope_per_m"] == pytest.approx(0.02) and reg["intercept"] == pytest.approx(0.0)
    assert reg["r"] == pytest.approx(1.0)
    assert reg["samples"] == 8 * 10 * 2  # steps 0..9, both ships
    assert out["saturated_after_meeting"] == 1.0 and out["saturated_before_meeting"] == 0.0
    assert out["norm_after_meeting_mean"] == pytest.approx(np.sqrt(3))
    grid = np.array(out["grid_mean_norm"], dtype=float)
    assert grid.shape == (31, 31)
    # the mean norm of a cell grows with the cell's distance from P
    centres = np.linspace(-1, 1, 32)[:-1] + 1 / 31  # in units of the grid extent
    r = np.hypot(*np.meshgrid(centres, centres, indexing="ij"))
    filled = np.isfinite(grid)
    assert filled.sum() >= 10
    assert np.corrcoef(r[filled], grid[filled])[0, 1] > 0.99
    assert out["norm_per_step"][0] == pytest.approx(0.4)
