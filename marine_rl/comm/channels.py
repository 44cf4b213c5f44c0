"""Communication channels as TorchRL transforms.

A channel sits between the talking and the listening agents. Messages are actions: the env
delivers what a group sent at step ``t`` to the listeners at ``t + 1`` under the observation key
``(group, "message_in")`` (zeros after reset), passing it unchanged, i.e. over a perfect channel.
A channel appended to the env (``TransformedEnv(env, channel)``) then acts on every such key:

- :class:`PerfectChannel`: identity.
- :class:`BlockedChannel`: zeros (the "blocked communication" baseline).
- :class:`BinarySymmetricChannel`: messages are bits; each bit flips independently with
  probability ``p_e``. Inputs that are not exactly 0/1 are first thresholded (``m >= 0.5`` → 1).
  The received spec becomes :class:`~torchrl.data.Binary`; ``binary = True`` tells the env
  factory that the talking group's message action must be bits.
- :class:`AWGNChannel`: each message vector is normalised to average power 1,
  ``m ← √k·m/‖m‖`` (a zero message stays zero), then ``N(0, σ²)`` noise is added to every element;
  ``σ² = 10^(−snr_db/10)`` or ``sigma2`` given directly (exactly one of them).

Rollout contract: the channel never touches actions. For every key
``(group, "message_in")`` it acts on, it writes the uncorrupted value, as the env delivered it (not
thresholded, not normalised), under ``(group, "message_sent")``, declared in the observation spec,
and overwrites ``(group, "message_in")`` with what the listeners receive. The talking agent's
raw action stays where the env keeps it.

Reset semantics: after a reset the listeners have received nothing yet, so ``message_in`` is the
env's zeros, *not* corrupted (AWGN would otherwise turn a zero message into noise, BSC would flip
zero bits), and ``message_sent`` is zeros too. On a partial reset (root ``"_reset"`` mask) TorchRL
keeps the rows of the envs that are not reset from the input tensordict, so their received messages
are exactly those of the last step: the channel draws no noise and changes nothing on reset.

Keys: with no ``in_keys`` the channel finds every observation key whose last element is
``"message_in"`` in its parent env's observation spec, once the env is known. With explicit
``in_keys`` it also runs standalone: ``channel(td)`` corrupts those keys of a plain TensorDict
(without ``in_keys`` and without an env, ``channel(td)`` acts on the ``"message_in"`` keys found in
``td``). A key not ending in ``"message_in"`` gets its raw copy under ``<last>_sent``.

Randomness: each channel owns one :class:`torch.Generator` per device, created lazily on the
data's device. ``seed=`` (constructor) or :meth:`Channel.manual_seed` seed it directly. Inside an
env, ``env.set_seed(s)`` seeds it with ``derive_channel_seed(s)`` (a fixed bit mix of ``s``, so the
channel's stream is not the env's own stream). TorchRL 0.15 does not seed transforms
(``TransformedEnv.set_seed`` only calls ``base_env.set_seed``), so the channel records the seed
through a small wrapper around ``base_env._set_seed`` installed when it is appended, and reseeds
before its next step or reset. Seed an env after appending the channel (as ``check_env_specs``
and collectors do). Unseeded, a channel draws its seed once from torch's global RNG, so
``torch.manual_seed`` makes it reproducible too. Generator states are part of the channel's
``state_dict`` (extra state), so a checkpointed env resumes the same noise stream.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torchrl.data import Binary, Composite, TensorSpec, Unbounded
from torchrl.envs import EnvBase, TransformedEnv
from torchrl.envs.transforms import Transform

from marine_rl.config.channel import ChannelConfig, resolve_sigma2, snr_db_to_sigma2
from marine_rl.config.schema import from_mapping, validate
from marine_rl.errors import ConfigError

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

MESSAGE_IN = "message_in"
MESSAGE_SENT = "message_sent"

_MASK64 = (1 << 64) - 1
_SEED_SALT = 0x636F6D6D5F636861  # "comm_cha": keeps channel streams apart from env streams
_SEED_ATTR = "_marine_rl_seed"
_EPOCH_ATTR = "_marine_rl_seed_epoch"


# --------------------------------------------------------------------------------------------
# Validation and small pure helpers


def _check_seed(seed: Any) -> int | None:
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ConfigError(f"channel.seed={seed!r} is not an integer")
    return seed


def derive_channel_seed(env_seed: int) -> int:
    """Channel seed from an env seed: splitmix64 of ``env_seed`` xor a fixed salt, on 63 bits."""
    z = ((env_seed ^ _SEED_SALT) + 0x9E3779B97F4A7C15) & _MASK64
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK64
    return (z ^ (z >> 31)) & ((1 << 63) - 1)


def _last(key: NestedKey) -> str:
    return key if isinstance(key, str) else key[-1]


def _sent_key(key: NestedKey) -> NestedKey:
    """``(g, "message_in")`` → ``(g, "message_sent")``; any other ``(…, x)`` → ``(…, "x_sent")``."""
    key = (key,) if isinstance(key, str) else tuple(key)
    last = MESSAGE_SENT if key[-1] == MESSAGE_IN else f"{key[-1]}_sent"
    new = (*key[:-1], last)
    return new[0] if len(new) == 1 else new


def _message_keys(keys: Sequence[NestedKey]) -> list[NestedKey]:
    return [key for key in keys if _last(key) == MESSAGE_IN]


# --------------------------------------------------------------------------------------------
# Seeding through the env (TorchRL 0.15 never calls a transform on env.set_seed)


class _SeedRecorder:
    """Stands in for ``env._set_seed`` on one env instance: seeds the env, then records the seed.

    ``EnvBase.set_seed`` calls ``self._set_seed(seed)``; every ``TransformedEnv.set_seed`` ends
    there. The channels attached to the env compare the recorded epoch with the last one they
    saw and reseed themselves. It holds the env strongly so that pickling/deep-copying the env
    reproduces it (the env is memoised before its ``__dict__`` is restored).
    """

    def __init__(self, env: EnvBase, original: Any = None) -> None:
        self.env = env
        self.original = original

    def __call__(self, seed: int | None) -> None:
        if self.original is None:
            type(self.env)._set_seed(self.env, seed)
        else:
            self.original(seed)
        state = self.env.__dict__
        state[_SEED_ATTR] = seed
        state[_EPOCH_ATTR] = state.get(_EPOCH_ATTR, 0) + 1


def _install_seed_recorder(env: EnvBase) -> int:
    """Install the recorder on ``env`` once; return the current seed epoch."""
    current = env.__dict__.get("_set_seed")
    if not isinstance(current, _SeedRecorder):
        env.__dict__["_set_seed"] = _SeedRecorder(env, current)
    return env.__dict__.get(_EPOCH_ATTR, 0)


# --------------------------------------------------------------------------------------------
# Channels


class Channel(Transform):
    """Base class: corrupts received messages ``(group, "message_in")``; see the module docstring.

    Args:
        in_keys: message keys to act on. ``None`` (default): every observation key ending in
            ``"message_in"`` of the parent env.

    Keyword Args:
        seed: seed of the channel's generator for standalone use; ``env.set_seed`` overrides it.

    Subclasses set ``name`` (the config name), ``binary`` (messages must be bits) and
    implement :meth:`_corrupt` (and :meth:`_received_spec` when the received spec changes).
    """

    name: ClassVar[str] = ""
    binary: ClassVar[bool] = False

    def __init__(
        self, in_keys: Sequence[NestedKey] | None = None, *, seed: int | None = None
    ) -> None:
        if isinstance(in_keys, (str, tuple)):
            in_keys = [in_keys]
        if in_keys is not None and len(in_keys) == 0:
            raise ConfigError("channel.in_keys=[] is empty: give message keys or None")
        super().__init__(in_keys=in_keys, out_keys=in_keys)
        self._auto_keys = in_keys is None
        self._seed = _check_seed(seed)
        self._generators: dict[torch.device, torch.Generator] = {}
        self._seed_epoch: int | None = None

    # ---- what each channel does -------------------------------------------------------------

    def _corrupt(self, message: torch.Tensor) -> torch.Tensor:
        """Received message for ``message`` ``[..., k]``; must return a new tensor."""
        raise NotImplementedError

    def _received_spec(self, spec: TensorSpec) -> TensorSpec:
        """Spec of the received message, given the spec of the sent one."""
        return spec.clone()

    # ---- randomness ---------------------------------------------------------------------------

    def manual_seed(self, seed: int) -> Channel:
        """Seed the channel's generators directly (standalone use); returns ``self``."""
        self._seed = _check_seed(seed)
        self._generators = {}
        return self

    def _set_seed(self, seed: int | None) -> None:
        """Seed from an env seed: ``derive_channel_seed(seed)``; ``None`` draws a fresh seed."""
        self._seed = None if seed is None else derive_channel_seed(_check_seed(seed))
        self._generators = {}

    def _generator(self, device: torch.device) -> torch.Generator:
        gen = self._generators.get(device)
        if gen is None:
            if self._seed is None:  # drawn once, from the global RNG: torch.manual_seed applies
                self._seed = int(torch.randint(0, 2**62, (1,)).item())
            gen = torch.Generator(device=device).manual_seed(self._seed)
            self._generators[device] = gen
        return gen

    def _base_env(self) -> EnvBase | None:
        # Walk the container weakrefs ourselves: ``Transform.container`` raises ValueError for
        # a transform inside a Compose that is not attached to an env yet (torchrl 0.15).
        node: Any = self
        while node is not None and not isinstance(node, EnvBase):
            ref = node.__dict__.get("_container")
            node = ref() if ref is not None else None
        return node.base_env if isinstance(node, TransformedEnv) else None

    def _sync_env_seed(self) -> None:
        """Adopt the env's seed if ``env.set_seed`` ran since this channel last looked."""
        env = self._base_env()
        if env is None:
            return
        epoch = _install_seed_recorder(env)
        if self._seed_epoch is None:
            self._seed_epoch = epoch
        elif epoch != self._seed_epoch:
            self._seed_epoch = epoch
            self._set_seed(env.__dict__.get(_SEED_ATTR))

    def set_container(self, container: Transform | EnvBase) -> None:
        super().set_container(container)
        self._sync_env_seed()

    def clone(self) -> Channel:
        copy = super().clone()
        copy._generators = {}
        copy._seed_epoch = None
        if self._auto_keys:
            copy.in_keys = None
            copy.out_keys = None
        return copy

    def get_extra_state(self) -> dict[str, Any]:
        return {
            "seed": self._seed,
            "generators": {str(d): g.get_state() for d, g in self._generators.items()},
        }

    def set_extra_state(self, state: dict[str, Any]) -> None:
        self._seed = state["seed"]
        self._generators = {}
        for device, gen_state in state["generators"].items():
            gen = torch.Generator(device=torch.device(device))
            gen.set_state(gen_state)
            self._generators[torch.device(device)] = gen

    # ---- keys and specs -----------------------------------------------------------------------

    def _discover(self, observation_spec: Composite) -> None:
        keys = _message_keys(list(observation_spec.keys(True, True)))
        if not keys:
            raise ConfigError(
                f"channel.name='{self.name}': the env has no observation key ending in "
                f"'{MESSAGE_IN}' for the channel to act on"
            )
        self.in_keys = keys
        self.out_keys = keys

    def _keys(self) -> list[NestedKey]:
        if self._auto_keys and not self.in_keys:
            parent = self.parent
            if parent is None:
                raise RuntimeError(f"{type(self).__name__} has no in_keys and no parent env")
            self._discover(parent.full_observation_spec)
        return list(self.in_keys)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        if self._auto_keys:
            self._discover(observation_spec)
        present = set(observation_spec.keys(True, True))
        for key in self.in_keys:
            if key not in present:
                raise KeyError(f"{type(self).__name__}: '{key}' is not in the observation spec")
            spec = observation_spec[key]
            observation_spec[_sent_key(key)] = spec.clone()
            observation_spec[key] = self._received_spec(spec)
        return observation_spec

    # ---- data paths ---------------------------------------------------------------------------

    def _transmit(self, tensordict: TensorDictBase, keys: Sequence[NestedKey]) -> TensorDictBase:
        for key in keys:
            message = tensordict.get(key)
            tensordict.set(_sent_key(key), message)
            tensordict.set(key, self._corrupt(message))
        return tensordict

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        """In ``env.step``: corrupt the messages received at ``t + 1``."""
        self._sync_env_seed()
        return self._transmit(next_tensordict, self._keys())

    def _reset(
        self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase
    ) -> TensorDictBase:
        """In ``env.reset``: nothing was received yet; keep the zeros, record them as sent."""
        self._sync_env_seed()
        for key in self._keys():
            tensordict_reset.set(_sent_key(key), tensordict_reset.get(key).clone())
        return tensordict_reset

    def _reset_on_native_autoreset(
        self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase
    ) -> TensorDictBase:
        return self._reset(tensordict, tensordict_reset)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Standalone: corrupt ``in_keys`` (or the ``"message_in"`` keys of ``tensordict``)."""
        if self.in_keys:
            keys = list(self.in_keys)
        elif self.parent is not None:
            keys = self._keys()
        else:
            keys = _message_keys(list(tensordict.keys(True, True)))
        return self._transmit(tensordict, keys)

    def __repr__(self) -> str:
        params = ", ".join(f"{k}={v!r}" for k, v in self._params().items())
        keys = f"keys={list(self.in_keys)}" if self.in_keys else "keys=auto"
        return f"{type(self).__name__}({params}{', ' if params else ''}{keys})"

    def _params(self) -> dict[str, float]:
        return {}


class PerfectChannel(Channel):
    """Identity: the listeners receive exactly what was sent."""

    name = "perfect"

    def _corrupt(self, message: torch.Tensor) -> torch.Tensor:
        return message.clone()


class BlockedChannel(Channel):
    """Blocked communication: the listeners always receive zeros."""

    name = "blocked"

    def _corrupt(self, message: torch.Tensor) -> torch.Tensor:
        return torch.zeros_like(message)


class BinarySymmetricChannel(Channel):
    """Binary symmetric channel: each bit flips independently with probability ``p_e``.

    Messages are bits {0, 1} (any dtype; float in our envs). Values that are not exactly 0/1 are
    thresholded first (``m >= 0.5`` → 1, else 0). One uniform draw per bit is made whatever
    ``p_e``, so with one seed the flips at a smaller ``p_e`` are a subset of those at a larger one.
    """

    name = "bsc"
    binary = True

    def __init__(
        self,
        p_e: float,
        in_keys: Sequence[NestedKey] | None = None,
        *,
        seed: int | None = None,
    ) -> None:
        self.p_e = validate(ChannelConfig("bsc", p_e=p_e), "channel.").p_e
        super().__init__(in_keys, seed=seed)

    def _corrupt(self, message: torch.Tensor) -> torch.Tensor:
        bits = message >= 0.5
        draw = torch.rand(
            message.shape, generator=self._generator(message.device), device=message.device
        )
        return (bits ^ (draw < self.p_e)).to(message.dtype)

    def _received_spec(self, spec: TensorSpec) -> TensorSpec:
        return Binary(n=spec.shape[-1], shape=spec.shape, device=spec.device, dtype=spec.dtype)

    def _params(self) -> dict[str, float]:
        return {"p_e": self.p_e}


class AWGNChannel(Channel):
    """Additive white Gaussian noise on power-normalised messages.

    Each message vector ``m`` of ``k`` elements becomes ``√k·m/‖m‖`` (average power 1; a zero
    message stays zero), then ``N(0, σ²)`` noise is added to each element. Give exactly one of
    ``snr_db`` (σ² = 10^(−snr_db/10)) or ``sigma2``. ``message_dim``: the elements of one
    sender's message, where the received vector holds several senders' messages one after the
    other (a ship hearing n − 1 ships): each is normalised alone, so a message's power depends
    neither on the number of senders nor on silent ones; ``None``: the last dim is one message.
    """

    name = "awgn"

    def __init__(
        self,
        snr_db: float | None = None,
        sigma2: float | None = None,
        in_keys: Sequence[NestedKey] | None = None,
        *,
        message_dim: int | None = None,
        seed: int | None = None,
    ) -> None:
        validate(ChannelConfig("awgn", snr_db=snr_db, sigma2=sigma2), "channel.")
        self.snr_db, self.sigma2 = resolve_sigma2(snr_db, sigma2)
        self.sigma = math.sqrt(self.sigma2)
        self.message_dim = message_dim
        super().__init__(in_keys, seed=seed)

    @staticmethod
    def normalise(message: torch.Tensor, message_dim: int | None = None) -> torch.Tensor:
        """``√k·m/‖m‖`` per message of ``message_dim`` elements (``None``: the last dim) along
        the last dim (average power 1); zero messages stay zero."""
        if not message.is_floating_point():
            message = message.to(torch.get_default_dtype())
        k = message.shape[-1] if message_dim is None else message_dim
        if message.shape[-1] % k:
            raise ConfigError(
                f"message_dim={k} does not divide the {message.shape[-1]} received values"
            )
        messages = message.unflatten(-1, (-1, k))
        norm = torch.linalg.vector_norm(messages, dim=-1, keepdim=True)
        scaled = messages / norm.clamp_min(torch.finfo(message.dtype).tiny) * math.sqrt(k)
        return torch.where(norm > 0, scaled, torch.zeros_like(scaled)).flatten(-2)

    def _corrupt(self, message: torch.Tensor) -> torch.Tensor:
        signal = self.normalise(message, self.message_dim)
        noise = torch.randn(
            signal.shape,
            generator=self._generator(signal.device),
            device=signal.device,
            dtype=signal.dtype,
        )
        return signal + self.sigma * noise

    def _received_spec(self, spec: TensorSpec) -> TensorSpec:
        dtype = spec.dtype if spec.dtype.is_floating_point else torch.get_default_dtype()
        return Unbounded(shape=spec.shape, device=spec.device, dtype=dtype)

    def _params(self) -> dict[str, float]:
        return {"snr_db": self.snr_db, "sigma2": self.sigma2}


# --------------------------------------------------------------------------------------------
# Config schema and factory

CHANNELS: dict[str, type[Channel]] = {
    cls.name: cls for cls in (PerfectChannel, BlockedChannel, BinarySymmetricChannel, AWGNChannel)
}


def make_channel(
    cfg: ChannelConfig | Mapping[str, Any],
    *,
    in_keys: Sequence[NestedKey] | None = None,
    message_dim: int | None = None,
    seed: int | None = None,
) -> Channel:
    """Build the channel transform described by ``cfg`` (validated first); ``message_dim``:
    the elements of one sender's message (:class:`AWGNChannel`)."""
    if not isinstance(cfg, ChannelConfig):
        if not isinstance(cfg, Mapping):
            raise ConfigError(f"channel={cfg!r} is not a channel config mapping")
        cfg = from_mapping(ChannelConfig, dict(cfg), "channel.")
    validate(cfg, "channel.")
    if cfg.name == "bsc":
        return BinarySymmetricChannel(cfg.p_e, in_keys, seed=seed)
    if cfg.name == "awgn":
        return AWGNChannel(cfg.snr_db, cfg.sigma2, in_keys, message_dim=message_dim, seed=seed)
    return CHANNELS[cfg.name](in_keys, seed=seed)
