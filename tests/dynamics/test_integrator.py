"""The integrator the scenarios train with reproduces the validation manoeuvres."""

import math

import pytest
import torch

from marine_rl.config.registry import get_scenario
from marine_rl.dynamics.maneuvers import REFERENCE_DT, turning_circle, zigzag
from marine_rl.dynamics.params import ShipParams


@pytest.mark.parametrize("scenario", ["navigation", "collision"])
def test_training_substeps_match_the_fine_reference_within_2_percent(scenario):
    conf = get_scenario(scenario).config()  # the scenario's defaults
    params = ShipParams.load(conf.ship)
    h = conf.control_dt / math.ceil(conf.control_dt / conf.physics_dt - 1e-9)
    assert h > 1.0  # the point: a few long substeps, not the 0.05 s reference
    for run in (
        lambda dt, dtype: turning_circle(params, 35.0, dt=dt, dtype=dtype).summary(),
        lambda dt, dtype: zigzag(params, 10.0, dt=dt, dtype=dtype).summary(),
    ):
        ref, got = run(REFERENCE_DT, torch.float64), run(h, torch.float32)
        for key in ("advance_L", "tactical_diameter_L", "overshoot1_deg", "overshoot2_deg"):
            if key in ref:
                assert got[key] == pytest.approx(ref[key], rel=0.02), key
