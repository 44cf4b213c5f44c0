"""Ship dynamics: the batched MMG model, ship profiles and standard manoeuvres."""

from marine_rl.dynamics.mmg import MMG, STATE_FIELDS, initial_state, self_propulsion_revolutions
from marine_rl.dynamics.params import ShipParams, available_profiles

_MANEUVERS = ("TurningCircleResult", "ZigzagResult", "turning_circle", "zigzag")


def __getattr__(name: str):
    # Imported lazily so `python -m marine_rl.dynamics.maneuvers` does not load the module twice.
    if name in _MANEUVERS:
        from marine_rl.dynamics import maneuvers

        return getattr(maneuvers, name)
    raise AttributeError(f"module 'marine_rl.dynamics' has no attribute {name!r}")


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
