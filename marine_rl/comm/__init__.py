"""Communication channels between agents, as TorchRL transforms."""

from marine_rl.comm.channels import (
    MESSAGE_IN,
    MESSAGE_SENT,
    AWGNChannel,
    BinarySymmetricChannel,
    BlockedChannel,
    Channel,
    ChannelConfig,
    PerfectChannel,
    derive_channel_seed,
    make_channel,
    snr_db_to_sigma2,
)

__all__ = [
    "MESSAGE_IN",
    "MESSAGE_SENT",
    "AWGNChannel",
    "BinarySymmetricChannel",
    "BlockedChannel",
    "Channel",
    "ChannelConfig",
    "PerfectChannel",
    "derive_channel_seed",
    "make_channel",
    "snr_db_to_sigma2",
]
