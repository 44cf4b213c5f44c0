"""Schema of the communication channels (``conf/channel/<name>.yaml``), without torch."""

from __future__ import annotations

import math
from dataclasses import dataclass

from marine_rl.config.schema import param
from marine_rl.errors import ConfigError

#: Channel name -> the parameters it takes.
CHANNEL_PARAMS: dict[str, tuple[str, ...]] = {
    "perfect": (),
    "blocked": (),
    "bsc": ("p_e",),
    "awgn": ("snr_db", "sigma2"),
}


def snr_db_to_sigma2(snr_db: float) -> float:
    """Noise variance σ² = 10^(−SNR/10) for a signal of average power 1 (SNR in dB)."""
    return 10.0 ** (-snr_db / 10.0)


def resolve_sigma2(snr_db: float | None, sigma2: float | None) -> tuple[float, float]:
    """``(snr_db, sigma2)`` from exactly one of them, validated."""
    if (snr_db is None) == (sigma2 is None):
        raise ConfigError(
            "channel.snr_db / channel.sigma2: give exactly one of them for channel 'awgn' "
            f"(got snr_db={snr_db!r}, sigma2={sigma2!r})"
        )
    if snr_db is not None:
        try:
            sigma2 = snr_db_to_sigma2(snr_db)
        except OverflowError:
            sigma2 = math.inf
        if not math.isfinite(sigma2):
            raise ConfigError(f"channel.snr_db={snr_db!r} is too low: sigma2 overflows")
        return float(snr_db), sigma2
    snr_db = math.inf if sigma2 == 0.0 else -10.0 * math.log10(sigma2)
    return snr_db, float(sigma2)


@dataclass
class ChannelConfig:
    """A channel: ``perfect`` | ``blocked`` | ``bsc`` (bit flips with probability ``p_e``) |
    ``awgn`` (power-normalised messages plus N(0, σ²), by ``snr_db`` [dB] or by ``sigma2``)."""

    name: str = param("perfect", choices=tuple(CHANNEL_PARAMS))
    p_e: float | None = param(None, 0.0, 1.0)
    snr_db: float | None = None
    sigma2: float | None = param(None, 0.0)

    def check(self, prefix: str = "channel.") -> None:
        """Parameters must fit the channel: ``p_e`` for bsc, ``snr_db`` or ``sigma2`` for awgn."""
        params = CHANNEL_PARAMS[self.name]
        for field in ("p_e", "snr_db", "sigma2"):
            value = getattr(self, field)
            if value is not None and field not in params:
                raise ConfigError(
                    f"{prefix}{field}={value!r} does not apply to channel '{self.name}' "
                    f"(its parameters: {', '.join(params) or 'none'})"
                )
        if self.name == "bsc" and self.p_e is None:
            raise ConfigError(f"{prefix}p_e is required for channel 'bsc': allowed [0, 1]")
        if self.name == "awgn":
            resolve_sigma2(self.snr_db, self.sigma2)

    @property
    def binary(self) -> bool:
        """Whether the channel carries bits (the talking actors then emit bits)."""
        return self.name == "bsc"
