"""Algorithms: MADDPG, IDDPG, MAPPO, IPPO and the PID baseline, by config name."""

from marine_rl.algos.maddpg import MADDPG, MADDPGConfig
from marine_rl.algos.mappo import MAPPO, MAPPOConfig
from marine_rl.algos.pid import PIDAlgorithm, PIDConfig

#: name -> (config schema, algorithm class); ``conf/algo/<name>.yaml`` holds the defaults.
ALGOS: dict[str, tuple[type, type]] = {
    "maddpg": (MADDPGConfig, MADDPG),
    "iddpg": (MADDPGConfig, MADDPG),
    "mappo": (MAPPOConfig, MAPPO),
    "ippo": (MAPPOConfig, MAPPO),
    "pid": (PIDConfig, PIDAlgorithm),
}


def make_algo(cfg: dict, env, scenario: str, total_frames: int, device: str = "cpu"):
    """Build the algorithm named by ``cfg["name"]`` for ``env``."""
    schema, cls = ALGOS[cfg["name"]]
    return cls(schema(**cfg), env, scenario, total_frames, device)


__all__ = ["ALGOS", "make_algo"]
