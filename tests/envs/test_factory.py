"""make_env: every scenario × channel composes into a valid TorchRL env."""

import pytest
import torch
from torchrl.data import Binary
from torchrl.envs.utils import check_env_specs, step_mdp

from marine_rl.comm import AWGNChannel, BinarySymmetricChannel, PerfectChannel
from marine_rl.config.registry import get_scenario
from marine_rl.config.store import compose
from marine_rl.envs import make_env
from marine_rl.envs.factory import scenario_config
from marine_rl.errors import ConfigError
from marine_rl.resources import load_conf

SCENARIOS = ["navigation", "collision"]
CHANNELS = ["perfect", "blocked", "bsc", "awgn"]
LISTENER = {"navigation": ("ships", "message_in"), "collision": ("ships", "message_in")}


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("channel", CHANNELS)
def test_check_env_specs_for_every_scenario_and_channel(scenario, channel):
    env = make_env(scenario, channel, num_envs=4, seed=0)
    check_env_specs(env)
    spec = env.observation_spec[LISTENER[scenario]]
    assert isinstance(spec, Binary) == (channel == "bsc")


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_rollout_keeps_raw_and_received_messages(scenario):
    env = make_env(scenario, {"name": "awgn", "sigma2": 0.5}, num_envs=16, seed=1)
    td = env.rollout(5)
    sent = td["next", "ships", "message_sent"]
    received = td["next", "ships", "message_in"]
    assert sent.shape == received.shape
    assert not torch.equal(sent, received)  # noise was added
    # what the talking agents emitted at t is what was sent to the listeners at t+1
    if scenario == "navigation":
        emitted = td["speaker", "action"].expand_as(sent)
    else:
        emitted = td["ships", "action"][..., 2:].flip(-2)  # two ships: each hears the other
    torch.testing.assert_close(sent, emitted.clamp(-1, 1))


def test_default_channels():
    assert isinstance(make_env("navigation").transform[0], PerfectChannel)
    assert isinstance(make_env("collision").transform[0], AWGNChannel)
    env = make_env("collision", "bsc")
    assert isinstance(env.transform[0], BinarySymmetricChannel) and env.base_env.binary_messages


def test_partial_reset_zeroes_only_the_reset_envs_under_a_noisy_channel():
    env = make_env("collision", "awgn", num_envs=6, seed=3)
    td = env.reset()
    for _ in range(3):
        td = step_mdp(env.rand_step(td))
    before = td["ships", "message_in"].clone()
    assert (before != 0).all()
    mask = torch.tensor([True, False, True, False, False, False]).unsqueeze(-1)
    out = env.reset(td.clone().set("_reset", mask))
    after = out["ships", "message_in"]
    assert (after[mask.squeeze(-1)] == 0).all()
    torch.testing.assert_close(after[~mask.squeeze(-1)], before[~mask.squeeze(-1)])


def test_same_seed_same_rollout_through_the_channel():
    a = make_env("navigation", "bsc", num_envs=8, seed=5).rollout(10, break_when_any_done=False)
    b = make_env("navigation", "bsc", num_envs=8, seed=5).rollout(10, break_when_any_done=False)
    # actions differ (rand_step uses the global RNG), so compare what the env drew itself
    assert torch.equal(a["speaker", "observation"][:, 0], b["speaker", "observation"][:, 0])
    c = make_env("navigation", "bsc", num_envs=8, seed=6).rollout(1)
    assert not torch.equal(a["ships", "observation"][:, 0], c["ships", "observation"][:, 0])


@pytest.mark.parametrize(
    ("channel", "needle"),
    [
        ({"name": "bsc", "p_e": 1.5}, "channel.p_e=1.5 is out of range: allowed [0, 1]"),
        ({"name": "awgn", "sigma2": -1.0}, "channel.sigma2=-1.0 is out of range"),
        ({"name": "awgn", "snr_db": 10.0, "sigma2": 0.1}, "snr_db"),
        ("morse", "channel='morse' is unknown: choose one of awgn, blocked, bsc, perfect"),
    ],
)
def test_bad_channel_is_one_line(channel, needle):
    with pytest.raises(ConfigError) as err:
        make_env("navigation", channel)
    assert needle in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize(
    ("scenario", "needle"),
    [
        ({"name": "navigation", "n_landmarks": 0}, "n_landmarks=0 is out of range"),
        ({"name": "collision", "n_ships": 1}, "n_ships=1 is out of range: allowed [2, inf)"),
        ({"name": "collision", "r1": 90.0, "r2": 50.0}, "r2=50.0 is out of range"),
        ({"name": "navigation", "speed_of_light": 1}, "scenario.speed_of_light is not a field"),
        ({"name": "sailing"}, "scenario.name='sailing' is unknown"),
    ],
)
def test_bad_scenario_is_one_line(scenario, needle):
    with pytest.raises(ConfigError) as err:
        make_env(scenario)
    assert needle in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_shipped_scenario_files_match_their_schema(scenario):
    # the files are thin: a defaults list naming the schema, whose defaults they keep
    assert load_conf("scenario", scenario) == {}
    cfg = scenario_config(scenario)
    assert cfg.name == scenario
    assert type(cfg) is get_scenario(scenario).config
    assert cfg == type(cfg)()  # the files hold the documented defaults
    composed = compose("config", [f"+scenario={scenario}", "+algo=pid"])["scenario"]
    assert scenario_config(composed) == cfg
