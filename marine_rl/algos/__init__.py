"""Algorithms: MADDPG / IDDPG, MAPPO / IPPO and the PID baseline behind one protocol."""

from marine_rl.algos.base import Algorithm, make_algo
from marine_rl.algos.losses import MADDPGLoss
from marine_rl.algos.maddpg import MADDPG
from marine_rl.algos.mappo import MAPPO
from marine_rl.algos.pid import PIDAlgorithm, PIDPolicy

__all__ = ["MADDPG", "MAPPO", "Algorithm", "MADDPGLoss", "PIDAlgorithm", "PIDPolicy", "make_algo"]
