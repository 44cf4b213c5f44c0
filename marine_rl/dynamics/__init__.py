"""Ship dynamics: the batched MMG model, ship profiles and standard manoeuvres."""

from marine_rl.dynamics.maneuvers import TurningCircleResult, ZigzagResult, turning_circle, zigzag
from marine_rl.dynamics.mmg import MMG, STATE_FIELDS, initial_state, self_propulsion_revolutions
from marine_rl.dynamics.params import ShipParams, available_profiles

__all__ = [
    "MMG",
    "STATE_FIELDS",
    "ShipParams",
    "TurningCircleResult",
    "ZigzagResult",
    "available_profiles",
    "initial_state",
    "self_propulsion_revolutions",
    "turning_circle",
    "zigzag",
]
