"""Channels as TorchRL transforms: statistics, delay, resets, seeding, specs, config.

Statistical tests use fixed seeds; every tolerance is 5 standard deviations of the estimator
(derived in the comments), so a correct channel fails with probability < 1e-6 per assertion.
"""

from __future__ import annotations

import math
import pathlib

import pytest
import torch
import yaml
from tensordict import TensorDict
from torchrl.data import Binary, Bounded, Categorical, Composite, Unbounded
from torchrl.envs import Compose, EnvBase, StepCounter, TransformedEnv
from torchrl.envs.utils import check_env_specs

from marine_rl.comm import (
    AWGNChannel,
    BinarySymmetricChannel,
    BlockedChannel,
    ChannelConfig,
    PerfectChannel,
    make_channel,
)
from marine_rl.config.schema import validate
from marine_rl.envs.factory import make_env
from marine_rl.errors import ConfigError
from marine_rl.resources import load_conf

CONF = pathlib.Path(__file__).resolve().parents[2] / "conf" / "channel"
KEY = ("ships", "message_in")
SENT = ("ships", "message_sent")


class MockMessageEnv(EnvBase):
    """Speaker [num_envs, 1] sends a k-dim message action; ships [num_envs, n] get it at t+1.

    ``("ships", "message_in")`` is what the speaker sent at the previous step (a perfect channel),
    zeros after reset. Done/terminated/truncated at the root; env ``i`` is truncated after
    ``episode_lengths[i]`` steps, so rollouts without breaking reset envs partially.
    """

    batch_locked = True

    def __init__(self, num_envs=4, n_ships=3, k=4, binary=False, episode_lengths=None):
        super().__init__(batch_size=(num_envs,), device="cpu")
        self.n_ships, self.k = n_ships, k
        B = self.batch_size
        if binary:
            msg = Binary(n=k, shape=(*B, 1, k), dtype=torch.float32)
            inbox = Binary(n=k, shape=(*B, n_ships, k), dtype=torch.float32)
        else:
            msg = Bounded(-1.0, 1.0, (*B, 1, k))
            inbox = Unbounded((*B, n_ships, k))

        def group(n, **leaves):
            return Composite(**leaves, shape=(*B, n))

        self.full_observation_spec = Composite(
            speaker=group(1, observation=Unbounded((*B, 1, 1))),
            ships=group(n_ships, observation=Unbounded((*B, n_ships, 1)), message_in=inbox),
            shape=B,
        )
        self.full_action_spec = Composite(
            speaker=group(1, action=msg),
            ships=group(n_ships, action=Bounded(-1.0, 1.0, (*B, n_ships, 1))),
            shape=B,
        )
        self.full_reward_spec = Composite(
            speaker=group(1, reward=Unbounded((*B, 1, 1))),
            ships=group(n_ships, reward=Unbounded((*B, n_ships, 1))),
            shape=B,
        )
        flag = Categorical(2, (*B, 1), dtype=torch.bool)
        self.full_done_spec = Composite(
            done=flag.clone(), terminated=flag.clone(), truncated=flag.clone(), shape=B
        )
        if episode_lengths is None:
            episode_lengths = 2 + torch.arange(num_envs) % 3
        self.episode_lengths = torch.as_tensor(episode_lengths)
        self.count = torch.zeros(B, dtype=torch.long)
        self.inbox = torch.zeros((*B, n_ships, k))

    def _obs(self, done: torch.Tensor) -> TensorDict:
        B, n = self.batch_size, self.n_ships
        t = self.count.to(torch.float32).view(*B, 1, 1)
        ships = {"observation": t.expand(*B, n, 1).clone(), "message_in": self.inbox.clone()}
        return TensorDict(
            {
                "speaker": TensorDict({"observation": t.clone()}, batch_size=(*B, 1)),
                "ships": TensorDict(ships, batch_size=(*B, n)),
                "done": done.clone(),
                "terminated": torch.zeros_like(done),
                "truncated": done.clone(),
            },
            batch_size=B,
        )

    def _reset(self, tensordict=None, **kwargs):
        B = self.batch_size
        mask = torch.ones(B, dtype=torch.bool)
        if tensordict is not None and "_reset" in tensordict.keys():
            mask = tensordict.get("_reset").reshape(B)
        self.count = torch.where(mask, 0, self.count)
        self.inbox = torch.where(mask.view(-1, 1, 1), 0.0, self.inbox)
        return self._obs(torch.zeros((*B, 1), dtype=torch.bool))

    def _step(self, tensordict):
        B, n = self.batch_size, self.n_ships
        self.inbox = tensordict.get(("speaker", "action")).expand(*B, n, self.k).clone()
        self.count = self.count + 1
        out = self._obs((self.count >= self.episode_lengths).view(*B, 1))
        out.set(("speaker", "reward"), torch.zeros((*B, 1, 1)))
        out.set(("ships", "reward"), torch.zeros((*B, n, 1)))
        return out

    def _set_seed(self, seed):
        self.rng = torch.Generator().manual_seed(0 if seed is None else seed)


def policy(td):
    """Deterministic messages in (-1, 1) that change every step; ships stay still."""
    B = td.batch_size
    t = td.get(("speaker", "observation"))
    message = torch.sin(3.0 * t + torch.arange(4.0).view(1, 1, 4))
    td.set(("speaker", "action"), message.expand(*B, 1, 4).clone())
    td.set(("ships", "action"), torch.zeros((*B, 3, 1)))
    return td


def bit_policy(td):
    td = policy(td)
    td.set(("speaker", "action"), (td.get(("speaker", "action")) > 0).float())
    return td


CHANNELS = {
    "perfect": lambda: PerfectChannel(),
    "blocked": lambda: BlockedChannel(),
    "bsc": lambda: BinarySymmetricChannel(p_e=0.1),
    "awgn": lambda: AWGNChannel(snr_db=10.0),
}


# --------------------------------------------------------------------------------------------
# Specs and rollouts through the env


@pytest.mark.parametrize("name", list(CHANNELS))
def test_check_env_specs_with_each_channel(name):
    binary = name == "bsc"
    check_env_specs(MockMessageEnv(binary=binary), seed=0)
    env = TransformedEnv(MockMessageEnv(binary=binary), CHANNELS[name]())
    check_env_specs(env, seed=0)
    spec = env.full_observation_spec
    assert SENT in spec.keys(True, True)
    assert spec[KEY].shape == spec[SENT].shape == (4, 3, 4)
    if binary:
        assert isinstance(spec[KEY], Binary)
        assert spec[KEY].dtype == torch.float32


@pytest.mark.parametrize("name", list(CHANNELS))
def test_rollout_keeps_raw_message_as_message_sent(name):
    env = TransformedEnv(MockMessageEnv(), CHANNELS[name]())
    env.set_seed(0)
    td = env.rollout(10, bit_policy if name == "bsc" else policy, break_when_any_done=False)
    sent, received = td["next", *SENT], td["next", *KEY]
    action = td["speaker", "action"].expand_as(sent)
    assert torch.equal(sent, action)  # what the speaker emitted at t, as the env delivered it
    if name == "perfect":
        assert torch.equal(received, sent)
    elif name == "blocked":
        assert torch.equal(received, torch.zeros_like(sent))
    else:
        assert not torch.equal(received, sent)


def test_delay_sent_at_t_received_at_t_plus_1_zeros_after_reset():
    env = TransformedEnv(MockMessageEnv(), PerfectChannel())
    td = env.rollout(12, policy, break_when_any_done=False)
    sent_t = td["speaker", "action"].expand(4, 12, 3, 4)
    assert torch.equal(td["next", *KEY], sent_t)  # received at t+1 = sent at t
    inbox = td[(*KEY,)]  # what the ships observe when acting at t
    assert torch.equal(inbox[:, 0], torch.zeros_like(inbox[:, 0]))  # first step after reset
    done = td["next", "done"].squeeze(-1)  # [4, 12]
    assert done.any() and not done.all()  # envs reset at different times (partial resets)
    after_reset = torch.zeros_like(done)
    after_reset[:, 1:] = done[:, :-1]
    assert torch.equal(inbox[after_reset], torch.zeros_like(inbox[after_reset]))
    carried = ~after_reset
    carried[:, 0] = False
    previous = torch.zeros_like(inbox)
    previous[:, 1:] = sent_t[:, :-1]
    assert torch.equal(inbox[carried], previous[carried])


@pytest.mark.parametrize(
    "channel", [AWGNChannel(sigma2=1.0), BinarySymmetricChannel(p_e=1.0)], ids=["awgn", "bsc"]
)
def test_reset_gives_uncorrupted_zeros(channel):
    # AWGN would turn a zero message into noise and BSC at p_e=1 would flip every bit to 1.
    env = TransformedEnv(MockMessageEnv(), channel)
    td = env.reset()
    assert torch.equal(td[KEY], torch.zeros(4, 3, 4))
    assert torch.equal(td[SENT], torch.zeros(4, 3, 4))


def test_partial_reset_zeroes_only_reset_envs():
    env = TransformedEnv(MockMessageEnv(episode_lengths=[100] * 4), AWGNChannel(sigma2=0.5))
    env.set_seed(0)
    td = env.reset()
    for _ in range(3):
        td = env.step(policy(td))
        td = td["next"].clone()
    before = td.clone()
    assert (before[KEY] != 0).all()
    mask = torch.tensor([True, False, True, False])
    td.set("_reset", mask.view(4, 1))
    out = env.reset(td)
    for key in (KEY, SENT):
        assert torch.equal(out[key][mask], torch.zeros(2, 3, 4))
        assert torch.equal(out[key][~mask], before[key][~mask])  # untouched, not re-noised


# --------------------------------------------------------------------------------------------
# Binary symmetric channel


def random_bits(n: int, seed: int) -> torch.Tensor:
    gen = torch.Generator().manual_seed(seed)
    return torch.randint(0, 2, (n, 8), generator=gen).float()


@pytest.mark.parametrize("p_e", [0.0, 0.1, 0.3, 0.5])
def test_bsc_flip_rate_matches_p_e(p_e):
    n_msg = 32768  # x 8 bits = 262144 independent Bernoulli(p_e) flips
    sent = random_bits(n_msg, seed=1)
    td = TensorDict({KEY: sent.clone()}, batch_size=[n_msg])
    out = BinarySymmetricChannel(p_e, in_keys=[KEY], seed=7)(td)
    received = out[KEY]
    assert torch.equal(out[SENT], sent)
    assert set(received.unique().tolist()) <= {0.0, 1.0}
    n = sent.numel()
    rate = (received != sent).float().mean().item()
    sigma = math.sqrt(p_e * (1 - p_e) / n)  # binomial std of the flip rate
    print(f"BSC p_e={p_e}: measured flip rate {rate:.5f} (5 sigma = {5 * sigma:.5f})")
    assert abs(rate - p_e) <= 5 * sigma  # at p_e = 0 this is exact: no flip at all


def plug_in_mutual_information(x: torch.Tensor, y: torch.Tensor) -> float:
    """Plug-in estimate of I(X; Y) in bits for two binary samples."""
    joint = torch.zeros(2, 2, dtype=torch.float64)
    joint.index_put_((x.long(), y.long()), torch.ones(x.numel(), dtype=torch.float64), True)
    joint /= x.numel()
    px, py = joint.sum(1, keepdim=True), joint.sum(0, keepdim=True)
    terms = joint * torch.log2(joint / (px * py))
    return torch.nan_to_num(terms).sum().item()


def test_bsc_half_carries_no_information():
    n_msg = 32768
    sent = random_bits(n_msg, seed=2)
    n = sent.numel()
    out = BinarySymmetricChannel(0.5, in_keys=[KEY], seed=3)(TensorDict({KEY: sent}, [n_msg]))
    mi = plug_in_mutual_information(sent.flatten(), out[KEY].flatten())
    # Under independence 2 n ln2 · MI_hat is the G statistic, ~ chi2 with (2-1)(2-1) = 1 dof:
    # mean (its bias) 1/(2 n ln2) bits; P(chi2_1 > 25) = 5.7e-7, the 5-sigma level.
    bias = 1 / (2 * n * math.log(2))
    print(f"BSC p_e=0.5: MI = {mi:.2e} bits (bias {bias:.2e}, bound {25 * bias:.2e})")
    assert 0.0 <= mi < 25 * bias
    # Sanity check of the estimator: at p_e = 0.1, I = 1 - H2(0.1) = 0.531 bits. Its std is
    # sqrt(Var[log2 p(x,y)/(p(x)p(y))] / n); the variance is 0.9·log2(1.8)² + 0.1·log2(0.2)² - I².
    out = BinarySymmetricChannel(0.1, in_keys=[KEY], seed=3)(TensorDict({KEY: sent}, [n_msg]))
    mi = plug_in_mutual_information(sent.flatten(), out[KEY].flatten())
    exact = 1 + 0.1 * math.log2(0.1) + 0.9 * math.log2(0.9)
    var = 0.9 * math.log2(1.8) ** 2 + 0.1 * math.log2(0.2) ** 2 - exact**2
    assert abs(mi - exact) < 5 * math.sqrt(var / n)


def test_bsc_thresholds_soft_inputs_and_is_binary():
    assert BinarySymmetricChannel.binary and not AWGNChannel.binary
    soft = torch.tensor([[0.0, 0.2, 0.49, 0.5, 0.7, 1.0, -3.0, 4.0]])
    out = BinarySymmetricChannel(0.0, in_keys=["m"], seed=0)(TensorDict({"m": soft}, [1]))
    assert torch.equal(out["m"], torch.tensor([[0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.0, 1.0]]))
    assert torch.equal(out["m_sent"], soft)  # raw, not thresholded
    out = BinarySymmetricChannel(1.0, in_keys=["m"], seed=0)(TensorDict({"m": soft}, [1]))
    assert torch.equal(out["m"], torch.tensor([[1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]]))


# --------------------------------------------------------------------------------------------
# AWGN channel


@pytest.mark.parametrize(
    ("kwargs", "sigma2"),
    [({"snr_db": 10.0}, 0.1), ({"snr_db": 0.0}, 1.0), ({"sigma2": 0.5}, 0.5)],
    ids=["10dB", "0dB", "sigma2=0.5"],
)
def test_awgn_noise_power_matches_sigma2(kwargs, sigma2):
    gen = torch.Generator().manual_seed(4)
    sent = torch.randn(65536, 4, generator=gen, dtype=torch.float64)  # 262144 noise samples
    channel = AWGNChannel(**kwargs, in_keys=[KEY], seed=5)
    out = channel(TensorDict({KEY: sent.clone()}, [65536]))
    assert torch.equal(out[SENT], sent)
    noise = (out[KEY] - AWGNChannel.normalise(sent)).flatten()
    n = noise.numel()
    mean, var = noise.mean().item(), noise.var().item()
    # mean of n N(0, s2) samples: std sqrt(s2/n); sample variance: std s2·sqrt(2/(n-1)).
    print(f"AWGN sigma2={sigma2}: noise mean {mean:.2e}, variance {var:.5f}")
    assert abs(mean) <= 5 * math.sqrt(sigma2 / n)
    assert abs(var - sigma2) <= 5 * sigma2 * math.sqrt(2 / (n - 1))


def test_awgn_normalises_to_average_power_one_and_zero_stays_zero():
    gen = torch.Generator().manual_seed(6)
    m = 10.0 * torch.randn(1000, 3, 5, generator=gen)
    m[0] = 0.0  # three zero messages
    normalised = AWGNChannel.normalise(m)
    power = normalised.pow(2).mean(-1)  # (1/k) sum m_j^2
    assert torch.equal(normalised[0], torch.zeros(3, 5))
    assert torch.allclose(power[1:], torch.ones_like(power[1:]), atol=1e-5)  # float32 rounding
    # noiseless AWGN is normalisation only
    out = AWGNChannel(sigma2=0.0, in_keys=["m"], seed=0)(TensorDict({"m": m}, [1000]))
    assert torch.equal(out["m"], normalised)


def test_awgn_normalises_each_senders_message_alone():
    """A ship hearing several ships: each sender's message has power 1 whatever the others
    send, a silent sender (zeros) stays silent and takes no power from the rest; one sender's
    message normalises exactly as without message_dim."""
    gen = torch.Generator().manual_seed(7)
    heard = torch.randn(500, 4, 3, generator=gen) * torch.tensor([0.1, 1.0, 10.0, 1.0])[:, None]
    heard[:, 3] = 0.0  # a silent (absent) sender
    out = AWGNChannel.normalise(heard.flatten(-2), message_dim=3).unflatten(-1, (4, 3))
    power = out.pow(2).mean(-1)
    assert torch.allclose(power[:, :3], torch.ones(500, 3), atol=1e-5)
    assert torch.equal(out[:, 3], torch.zeros(500, 3))
    # the first sender's message is the same as if it were heard alone
    assert torch.allclose(out[:, 0], AWGNChannel.normalise(heard[:, 0]), atol=1e-6)
    one = heard[:, 1]
    assert torch.equal(AWGNChannel.normalise(one, message_dim=3), AWGNChannel.normalise(one))
    with pytest.raises(ConfigError, match="message_dim=5 does not divide the 12"):
        AWGNChannel.normalise(heard.flatten(-2), message_dim=5)


def test_env_channels_normalise_per_sender():
    """make_env tells the AWGN channel the scenario's message size: in a four-ship collision
    env each of the three messages a ship hears arrives at power 1 (noiseless channel)."""
    env = make_env(
        {"name": "collision", "n_ships": 4}, {"name": "awgn", "sigma2": 0.0}, num_envs=8, seed=0
    )
    td = env.rollout(3)
    heard = td["next", "ships", "message_in"].unflatten(-1, (3, 3))
    power = heard.pow(2).mean(-1)
    assert torch.allclose(power, torch.ones_like(power), atol=1e-5)


def test_snr_to_sigma2_conversion():
    assert AWGNChannel(snr_db=0.0).sigma2 == 1.0
    assert math.isclose(AWGNChannel(snr_db=10.0).sigma2, 0.1, rel_tol=1e-15)
    assert math.isclose(AWGNChannel(snr_db=20.0).sigma2, 0.01, rel_tol=1e-15)
    assert math.isclose(AWGNChannel(snr_db=-3.0).sigma2, 10**0.3, rel_tol=1e-15)
    assert math.isclose(AWGNChannel(sigma2=0.1).snr_db, 10.0, rel_tol=1e-15)


# --------------------------------------------------------------------------------------------
# Perfect, blocked, standalone use


def test_perfect_is_identity_and_blocked_gives_zeros():
    m = torch.randn(5, 3, 4)
    out = PerfectChannel(in_keys=[KEY])(TensorDict({KEY: m.clone()}, [5]))
    assert torch.equal(out[KEY], m) and torch.equal(out[SENT], m)
    out = BlockedChannel(in_keys=[KEY])(TensorDict({KEY: m.clone()}, [5]))
    assert torch.equal(out[KEY], torch.zeros_like(m)) and torch.equal(out[SENT], m)


def test_standalone_on_plain_tensordict():
    m = torch.randn(6, 3, 4)
    td = TensorDict({"ships": TensorDict({"message_in": m.clone()}, [6, 3])}, [6])
    out = AWGNChannel(sigma2=0.5, in_keys=[("ships", "message_in")], seed=0)(td)
    again = AWGNChannel(sigma2=0.5, in_keys=[("ships", "message_in")], seed=0)(
        TensorDict({"ships": TensorDict({"message_in": m.clone()}, [6, 3])}, [6])
    )
    assert out[KEY].shape == m.shape and not torch.equal(out[KEY], m)
    assert torch.equal(out[SENT], m)
    assert torch.equal(out[KEY], again[KEY])  # same seed, same noise
    # without in_keys and without an env, the "message_in" keys of the data are used
    td2 = TensorDict({KEY: m.clone(), ("speaker", "message_in"): m[:, :1].clone()}, [6])
    out2 = BlockedChannel()(td2)
    assert not out2[KEY].any() and not out2["speaker", "message_in"].any()


def test_env_without_message_keys_is_refused():
    class Silent(MockMessageEnv):
        def __init__(self):
            super().__init__()
            del self.full_observation_spec["ships", "message_in"]

    env = TransformedEnv(Silent(), AWGNChannel(snr_db=5.0))
    with pytest.raises(ConfigError, match="message_in"):
        _ = env.full_observation_spec


# --------------------------------------------------------------------------------------------
# Seeding


def received(env, seed):
    env.set_seed(seed)
    return env.rollout(8, policy, break_when_any_done=False)["next", *KEY]


@pytest.mark.parametrize("name", ["awgn", "bsc"])
def test_env_set_seed_reproduces_received_messages(name):
    env = TransformedEnv(MockMessageEnv(), CHANNELS[name]())
    first, second, other = received(env, 11), received(env, 11), received(env, 12)
    assert torch.equal(first, second)
    assert not torch.equal(first, other)
    # same stream when the channel sits in a Compose or is appended later
    composed = TransformedEnv(MockMessageEnv(), Compose(StepCounter(), CHANNELS[name]()))
    assert torch.equal(received(composed, 11), first)
    appended = TransformedEnv(MockMessageEnv())
    appended.append_transform(CHANNELS[name]())
    assert torch.equal(received(appended, 11), first)


def test_standalone_seed_and_state_dict():
    m = torch.randn(64, 4)
    channel = AWGNChannel(sigma2=1.0, in_keys=["m"], seed=3)
    a = channel(TensorDict({"m": m.clone()}, [64]))["m"]
    state = channel.state_dict()
    b = channel(TensorDict({"m": m.clone()}, [64]))["m"]
    assert not torch.equal(a, b)  # the stream moves on
    restored = AWGNChannel(sigma2=1.0, in_keys=["m"])
    restored.load_state_dict(state)
    assert torch.equal(restored(TensorDict({"m": m.clone()}, [64]))["m"], b)
    channel.manual_seed(3)
    assert torch.equal(channel(TensorDict({"m": m.clone()}, [64]))["m"], a)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")
def test_channel_on_cuda():
    m = torch.randn(32, 3, 4, device="cuda")
    for channel in (AWGNChannel(sigma2=0.3, in_keys=[KEY]), BinarySymmetricChannel(0.2, [KEY])):
        a = channel.manual_seed(1)(TensorDict({KEY: m.clone()}, [32], device="cuda"))[KEY]
        b = channel.manual_seed(1)(TensorDict({KEY: m.clone()}, [32], device="cuda"))[KEY]
        assert a.device.type == "cuda" and torch.equal(a, b)


# --------------------------------------------------------------------------------------------
# Bad input, config schema and YAML files


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (
            lambda: BinarySymmetricChannel(p_e=1.5),
            "channel.p_e=1.5 is out of range: allowed [0, 1]",
        ),
        (lambda: BinarySymmetricChannel(p_e=-0.1), "channel.p_e"),
        (lambda: BinarySymmetricChannel(p_e="high"), "channel.p_e"),
        (lambda: AWGNChannel(sigma2=-1.0), "channel.sigma2=-1.0 is out of range"),
        (lambda: AWGNChannel(snr_db=math.inf), "channel.snr_db"),
        (lambda: AWGNChannel(snr_db=math.nan), "channel.snr_db"),
        (lambda: AWGNChannel(snr_db=10.0, sigma2=0.1), "channel.snr_db / channel.sigma2"),
        (lambda: AWGNChannel(), "channel.snr_db / channel.sigma2"),
        (
            lambda: make_channel({"name": "bsc", "p_e": 2}),
            "channel.p_e=2 is out of range: allowed [0, 1]",
        ),
        (lambda: make_channel({"name": "bsc"}), "channel.p_e is required"),
        (lambda: make_channel({"name": "awgn", "p_e": 0.1, "snr_db": 3}), "channel.p_e"),
        (lambda: make_channel({"name": "bsc", "pe": 0.1}), "channel.pe is not a field of channel"),
        (lambda: PerfectChannel(seed=1.5), "channel.seed"),
    ],
)
def test_bad_input_raises_one_line_config_error(make, field):
    with pytest.raises(ConfigError) as info:
        make()
    message = str(info.value)
    assert field in message and "\n" not in message


def test_unknown_channel_name_lists_choices():
    with pytest.raises(ConfigError) as info:
        make_channel(ChannelConfig(name="morse"))
    assert str(info.value) == (
        "channel.name='morse' is unknown: choose one of perfect, blocked, bsc, awgn"
    )


@pytest.mark.parametrize(
    ("name", "cls", "params"),
    [
        ("perfect", PerfectChannel, {}),
        ("blocked", BlockedChannel, {}),
        ("bsc", BinarySymmetricChannel, {"p_e": 0.1}),
        ("awgn", AWGNChannel, {"snr_db": 10.0, "sigma2": 0.1}),
    ],
)
def test_yaml_configs_build_their_channel(name, cls, params):
    # the YAML files are thin: a Hydra defaults list naming the schema, then the values
    assert yaml.safe_load((CONF / f"{name}.yaml").read_text())["defaults"][0] == "channel_schema"
    data = load_conf("channel", name)
    assert data["name"] == name
    channel = make_channel(validate(ChannelConfig(**data), "channel."))
    assert type(channel) is cls
    for attr, value in params.items():
        assert math.isclose(getattr(channel, attr), value, rel_tol=1e-12)
    # the dataclass is a valid Hydra structured-config schema
    omegaconf = pytest.importorskip("omegaconf")
    merged = omegaconf.OmegaConf.merge(omegaconf.OmegaConf.structured(ChannelConfig), data)
    assert type(make_channel(merged)) is cls
    assert type(make_channel(omegaconf.OmegaConf.to_object(merged))) is cls
