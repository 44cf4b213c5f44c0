"""marine_rl: TorchRL-native multi-agent RL for unmanned surface vehicles.

Public entry points: :func:`load_policy` (a trained policy and a matching env) and
:class:`Experiment` (a run driven from Python); the envs are in :mod:`marine_rl.envs`. Both are
imported on first use, so the config layer and the command-line checks run without torch.
"""

__version__ = "0.1.0"
__all__ = ["Experiment", "load_policy"]


def __getattr__(name: str):
    if name in __all__:
        from marine_rl import experiment  # torch and torchrl: loaded on first use

        return getattr(experiment, name)
    raise AttributeError(f"module 'marine_rl' has no attribute {name!r}")
