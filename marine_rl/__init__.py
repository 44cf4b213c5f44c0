"""marine_rl: TorchRL-native multi-agent RL for unmanned surface vehicles."""

__version__ = "0.1.0"
