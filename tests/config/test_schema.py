"""The torch-free config layer: field checks (types, ranges, choices), unknown keys, the run
config's resolution (what ``--cfg job`` prints), Hydra composition and sweep expansion."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
from dataclasses import asdict, dataclass

import pytest
import yaml
from hydra.core.config_store import ConfigStore

from marine_rl.config.algo import MADDPGConfig, MAPPOConfig, PIDConfig
from marine_rl.config.channel import ChannelConfig, resolve_sigma2, snr_db_to_sigma2
from marine_rl.config.registry import (
    ALGORITHMS,
    SCENARIOS,
    Scenario,
    get_algorithm,
    get_scenario,
    register_scenario,
)
from marine_rl.config.run import (
    RESUMABLE_FIELDS,
    EvaluateConfig,
    ExperimentConfig,
    RunConfig,
    build_run_config,
)
from marine_rl.config.scenario import (
    CollisionConfig,
    EncounterConfig,
    MPESpeakerListenerConfig,
    NavigationConfig,
)
from marine_rl.config.schema import from_mapping, param, validate
from marine_rl.config.store import (
    check_groups,
    compose,
    compose_jobs,
    compose_run,
    job_overrides,
    register_configs,
)
from marine_rl.errors import ConfigError
from marine_rl.resources import load_conf


def one_line_error(call, *args, **kwargs) -> str:
    with pytest.raises(ConfigError) as err:
        call(*args, **kwargs)
    message = str(err.value)
    assert "\n" not in message
    return message


# ---- a schema of every kind of field -----------------------------------------------------------
@dataclass
class Toy:
    count: int = param(3, 1)  # [1, inf)
    rate: float = param(0.5, 0.0, 1.0, low_open=True)  # (0, 1]
    share: float = param(0.5, 0.0, 1.0, high_open=True)  # [0, 1)
    flag: bool = True
    label: str = "a"
    mode: str = param("fast", choices=("fast", "slow"))
    widths: list[int] = param([8, 8], 1)
    maybe: float | None = param(None, 0.0)
    plain: float = 1.0  # no range
    tags: list[str] = param(["x"], choices=("x", "y"))


def test_defaults_are_valid_and_validate_returns_the_config():
    toy = Toy()
    assert validate(toy, "toy.") is toy
    # list defaults are fresh per instance
    a, b = Toy(), Toy()
    a.widths.append(1)
    assert b.widths == [8, 8]
    assert Toy.__dataclass_fields__["count"].metadata["low"] == 1


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("count", 2.5, "toy.count=2.5 must be an integer"),
        ("count", True, "toy.count=True must be an integer"),
        ("count", "3", "toy.count='3' must be an integer"),
        ("rate", "high", "toy.rate='high' must be a number"),
        ("rate", False, "toy.rate=False must be a number"),
        ("rate", math.nan, "toy.rate=nan must be a finite number"),
        ("plain", math.inf, "toy.plain=inf must be a finite number"),
        ("plain", -math.inf, "toy.plain=-inf must be a finite number"),
        ("flag", "yes", "toy.flag='yes': allowed true or false"),
        ("flag", 1, "toy.flag=1: allowed true or false"),
        ("label", 3, "toy.label=3 must be a string"),
        ("widths", "8,8", "toy.widths='8,8' must be a list of int"),
        ("widths", [8, 2.5], "toy.widths[1]=2.5 must be an integer"),
        ("maybe", "none", "toy.maybe='none' must be a number"),
    ],
)
def test_type_checks(field, value, message):
    assert one_line_error(validate, Toy(**{field: value}), "toy.") == message


def test_an_integer_valued_float_becomes_an_int():
    toy = validate(Toy(count=2.0, maybe=3.0), "toy.")
    assert toy.count == 2 and type(toy.count) is int
    assert type(toy.maybe) is float  # a float field keeps its float
    assert validate(ExperimentConfig(frames=2e5), "experiment.").frames == 200_000


def test_ints_pass_as_floats_and_none_passes_where_allowed():
    validate(Toy(rate=1, plain=-3, maybe=None), "toy.")
    validate(Toy(maybe=2), "toy.")
    with pytest.raises(ConfigError, match=r"toy\.count=None must be an integer"):
        validate(Toy(count=None), "toy.")


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("count", 0, "toy.count=0 is out of range: allowed [1, inf)"),
        ("rate", 0.0, "toy.rate=0.0 is out of range: allowed (0, 1]"),
        ("rate", 1.5, "toy.rate=1.5 is out of range: allowed (0, 1]"),
        ("share", 1.0, "toy.share=1.0 is out of range: allowed [0, 1)"),
        ("share", -0.1, "toy.share=-0.1 is out of range: allowed [0, 1)"),
        ("widths", [8, 0], "toy.widths=0 is out of range: allowed [1, inf)"),
        ("maybe", -1.0, "toy.maybe=-1.0 is out of range: allowed [0, inf)"),
    ],
)
def test_range_checks(field, value, message):
    assert one_line_error(validate, Toy(**{field: value}), "toy.") == message


def test_range_edges_that_are_allowed():
    validate(Toy(count=1, rate=1.0, share=0.0, maybe=0.0, widths=[1]), "toy.")


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("mode", "medium", "toy.mode='medium' is unknown: choose one of fast, slow"),
        ("tags", ["x", "z"], "toy.tags=['x', 'z'] is unknown: choose one of x, y"),
    ],
)
def test_choice_checks(field, value, message):
    assert one_line_error(validate, Toy(**{field: value}), "toy.") == message
    validate(Toy(mode="slow", tags=["y", "x"]), "toy.")


def test_the_prefix_names_the_part():
    assert one_line_error(validate, Toy(count=0)).startswith("count=0 ")
    assert one_line_error(validate, Toy(count=0), "algo.").startswith("algo.count=0 ")


def test_from_mapping_rejects_unknown_keys_naming_the_allowed_ones():
    message = one_line_error(from_mapping, Toy, {"count": 2, "colour": 1, "bogus": 2}, "toy.")
    assert message == (
        "toy.bogus is not a field of toy: allowed count, rate, share, flag, label, mode, widths, "
        "maybe, plain, tags"
    )
    assert from_mapping(Toy, {"count": 2}, "toy.") == Toy(count=2)
    assert one_line_error(from_mapping, Toy, {"count": 0}, "toy.").startswith("toy.count=0 is out")


# ---- the real schemas --------------------------------------------------------------------------
def every_schema_default():
    yield from (entry.config() for entry in SCENARIOS.values())
    yield from (entry.config(name=name) for name, entry in ALGORITHMS.items())
    yield from (ChannelConfig(), ExperimentConfig(), EvaluateConfig(), EncounterConfig())


@pytest.mark.parametrize("cfg", list(every_schema_default()), ids=lambda c: type(c).__name__)
def test_every_schema_default_is_valid(cfg):
    assert validate(cfg, "x.") is cfg


@pytest.mark.parametrize(
    ("cfg", "prefix", "message"),
    [
        (
            CollisionConfig(r1=-3.0),
            "scenario.",
            "scenario.r1=-3.0 is out of range: allowed (0, inf)",
        ),
        (
            CollisionConfig(n_ships=1),
            "scenario.",
            "scenario.n_ships=1 is out of range: allowed [2, inf)",
        ),
        (
            CollisionConfig(cooperative="no"),
            "scenario.",
            "scenario.cooperative='no': allowed true or false",
        ),
        (NavigationConfig(max_steps=2.5), "scenario.", "scenario.max_steps=2.5 must be an integer"),
        (
            NavigationConfig(goal_radius="far"),
            "scenario.",
            "scenario.goal_radius='far' must be a number",
        ),
        (
            NavigationConfig(start_speed=math.inf),
            "scenario.",
            "scenario.start_speed=inf must be a finite number",
        ),
        (
            MPESpeakerListenerConfig(listener_action="polar"),
            "scenario.",
            "scenario.listener_action='polar' is unknown: choose one of xy, mpe",
        ),
        (MADDPGConfig(tau=0.0), "algo.", "algo.tau=0.0 is out of range: allowed (0, 1]"),
        (
            MADDPGConfig(actor_hidden=[]),
            "algo.",
            "algo.actor_hidden=[]: a non-empty list of widths >= 1",
        ),
        (
            MADDPGConfig(name="ddpg"),
            "algo.",
            "algo.name='ddpg' is unknown: choose one of maddpg, iddpg",
        ),
        (
            MAPPOConfig(critic_hidden=[]),
            "algo.",
            "algo.critic_hidden=[]: a non-empty list of widths >= 1",
        ),
        (PIDConfig(kp=-1.0), "algo.", "algo.kp=-1.0 is out of range: allowed [0, inf)"),
        (
            ChannelConfig("bsc", p_e=1.5),
            "channel.",
            "channel.p_e=1.5 is out of range: allowed [0, 1]",
        ),
        (
            ExperimentConfig(frames=0),
            "experiment.",
            "experiment.frames=0 is out of range: allowed [1, inf)",
        ),
        (
            ExperimentConfig(loggers=["wandb"]),
            "experiment.",
            "experiment.loggers=['wandb'] is unknown: choose one of tensorboard, csv",
        ),
    ],
)
def test_field_messages_of_the_shipped_schemas(cfg, prefix, message):
    assert one_line_error(validate, cfg, prefix) == message


@pytest.mark.parametrize(
    ("cfg", "needle"),
    [
        (
            NavigationConfig(physics_dt=4.0),
            "scenario.physics_dt=4.0 is out of range: allowed (0, 3]",
        ),
        (
            NavigationConfig(landmark_distance_min=50.0),
            "scenario.landmark_distance_max=50.0 is out of range: allowed (50, inf)",
        ),
        (CollisionConfig(r1=90.0), "scenario.r2=90.0 is out of range: allowed (90, inf)"),
        (
            CollisionConfig(weight_head_on=0.0, weight_crossing=0.0, weight_overtaking=0.0),
            "are all 0",
        ),
        (
            CollisionConfig(radius_jitter=50.0),
            "scenario.radius_jitter=50.0 is out of range: allowed [0, 45]",
        ),
        (ChannelConfig("perfect", p_e=0.1), "channel.p_e=0.1 does not apply to channel 'perfect'"),
        (ChannelConfig("bsc"), "channel.p_e is required for channel 'bsc'"),
        (ChannelConfig("awgn"), "give exactly one of them"),
        (ChannelConfig("awgn", snr_db=3.0, sigma2=0.5), "give exactly one of them"),
    ],
)
def test_rules_that_tie_fields_together(cfg, needle):
    prefix = "channel." if isinstance(cfg, ChannelConfig) else "scenario."
    assert needle in one_line_error(validate, cfg, prefix)


def test_awgn_noise_from_snr_or_sigma2():
    assert snr_db_to_sigma2(10.0) == pytest.approx(0.1)
    assert resolve_sigma2(10.0, None) == pytest.approx((10.0, 0.1))
    assert resolve_sigma2(None, 0.01) == pytest.approx((20.0, 0.01))
    assert resolve_sigma2(None, 0.0) == (math.inf, 0.0)
    assert "too low" in one_line_error(resolve_sigma2, -4000.0, None)


# ---- the run config: validated and resolved ----------------------------------------------------
def run_of(scenario="navigation", algo="maddpg", **raw) -> RunConfig:
    return build_run_config({"scenario": {"name": scenario}, "algo": {"name": algo}, **raw})


def test_the_scenario_fills_channel_budget_and_algorithm_defaults():
    run = run_of("collision")
    assert isinstance(run.scenario, CollisionConfig) and run.scenario == CollisionConfig()
    assert run.channel == ChannelConfig("awgn", snr_db=10.0)  # conf/channel/awgn.yaml
    assert (run.experiment.frames, run.experiment.num_envs) == (600_000, 64)
    assert run.algo.actor_hidden == [256, 256] and run.algo.batch_size == 512
    assert run.seed == 0 and run.device == "cpu"
    nav = build_run_config(
        {
            "scenario": {"name": "navigation"},
            "algo": {"name": "iddpg", "batch_size": 32, "lr_actor": None},
            "channel": {"name": "bsc", "p_e": 0.2},
            "experiment": {"frames": 100},
            "seed": 4,
        }
    )
    assert nav.channel == ChannelConfig("bsc", p_e=0.2)
    assert nav.algo.name == "iddpg" and nav.algo.batch_size == 32  # given: kept
    assert nav.algo.lr_actor == 2e-3  # None: the scenario's default
    assert (nav.experiment.frames, nav.experiment.num_envs) == (100, 64)
    assert run_of("navigation", "mappo").algo == MAPPOConfig()  # no defaults to fill
    assert run_of("mpe_speaker_listener").channel is None
    assert run_of("mpe_speaker_listener").experiment.num_envs == 32


def test_the_resolved_config_round_trips_through_a_checkpoint_dict():
    for scenario, algo in (("collision", "maddpg"), ("navigation", "pid"), ("navigation", "ippo")):
        run = run_of(scenario, algo, seed=2)
        again = build_run_config(yaml.safe_load(yaml.safe_dump(run.to_dict())))
        assert again == run and again.to_dict() == run.to_dict()
    assert set(RESUMABLE_FIELDS) <= {f.name for f in dataclasses.fields(ExperimentConfig)}


@pytest.mark.parametrize(
    ("raw", "message"),
    [
        (
            {"algo": {"name": "maddpg"}},
            "no scenario: add +scenario=<name> with one of collision, mpe_speaker_listener, "
            "navigation",
        ),
        (
            {"scenario": {"name": "navigation"}},
            "no algo: add +algo=<name> with one of iddpg, ippo, maddpg, mappo, pid",
        ),
        (
            {"scenario": "navigation", "algo": {"name": "pid"}},
            "scenario='navigation' must be a config group: add +scenario=<name>",
        ),
        (
            {"scenario": {"name": "sailing"}, "algo": {"name": "pid"}},
            "scenario.name='sailing' is unknown: choose one of collision, "
            "mpe_speaker_listener, navigation",
        ),
        (
            {"scenario": {"name": "navigation"}, "algo": {"name": "ppo"}},
            "algo.name='ppo' is unknown: choose one of iddpg, ippo, maddpg, mappo, pid",
        ),
        ({"scenario": {"name": "navigation"}, "algo": {}}, "algo.name=None is unknown"),
        (
            {"scenario": {"name": "navigation"}, "algo": {"name": "pid"}, "sead": 1},
            "sead is not a config field: allowed seed, device, scenario, algo, channel, experiment",
        ),
        (
            {"scenario": {"name": "navigation", "n_ship": 2}, "algo": {"name": "pid"}},
            "scenario.n_ship is not a field of scenario: allowed name, n_ships",
        ),
        (
            {"scenario": {"name": "navigation"}, "algo": {"name": "maddpg", "lr": 0.1}},
            "algo.lr is not a field of algo: allowed name, actor_hidden",
        ),
        (
            {
                "scenario": {"name": "navigation"},
                "algo": {"name": "pid"},
                "channel": {"name": "bsc", "pe": 0.1},
            },
            "channel.pe is not a field of channel: allowed name, p_e, snr_db, sigma2",
        ),
        (
            {
                "scenario": {"name": "navigation"},
                "algo": {"name": "pid"},
                "experiment": {"frame": 5},
            },
            "experiment.frame is not a field of experiment: allowed frames",
        ),
        (
            {"scenario": {"name": "navigation"}, "algo": {"name": "pid"}, "seed": -1},
            "seed=-1 must be an integer >= 0",
        ),
        (
            {"scenario": {"name": "navigation"}, "algo": {"name": "pid"}, "seed": True},
            "seed=True must be an integer >= 0",
        ),
        (
            {"scenario": {"name": "navigation"}, "algo": {"name": "pid"}, "device": "tpu"},
            "device='tpu': choose cpu or cuda[:index]",
        ),
        (
            {"scenario": {"name": "mpe_speaker_listener"}, "algo": {"name": "pid"}},
            "algo.name='pid' is not available for scenario 'mpe_speaker_listener'",
        ),
        (
            {
                "scenario": {"name": "mpe_speaker_listener"},
                "algo": {"name": "mappo"},
                "channel": {"name": "perfect"},
            },
            "scenario 'mpe_speaker_listener' has no channel",
        ),
        (
            {"scenario": {"name": "collision", "r1": -3.0}, "algo": {"name": "pid"}},
            "scenario.r1=-3.0 is out of range: allowed (0, inf)",
        ),
        (
            {"scenario": {"name": "navigation"}, "algo": {"name": "maddpg", "batch_size": 0}},
            "algo.batch_size=0 is out of range: allowed [1, inf)",
        ),
        (
            {
                "scenario": {"name": "navigation"},
                "algo": {"name": "pid"},
                "experiment": {"keep_best": "maybe"},
            },
            "experiment.keep_best='maybe': allowed true or false",
        ),
    ],
)
def test_bad_run_configs_are_one_line(raw, message):
    assert message in one_line_error(build_run_config, raw)


# ---- the registries ----------------------------------------------------------------------------
def test_registries_name_their_schemas_and_classes():
    assert set(SCENARIOS) == {
        "navigation",
        "collision",
        "mpe_speaker_listener",
        "vmas_speaker_listener",
    }
    assert set(ALGORITHMS) == {"maddpg", "iddpg", "mappo", "ippo", "pid"}
    assert get_scenario("collision").config is CollisionConfig
    assert get_scenario("collision").env == "marine_rl.envs.collision:ShipCollisionEnv"
    assert get_algorithm("ippo").config is MAPPOConfig
    assert get_algorithm("iddpg").cls == get_algorithm("maddpg").cls
    assert "sailing" in one_line_error(get_scenario, "sailing")
    assert "ddpg" in one_line_error(get_algorithm, "ddpg")


def test_register_scenario_adds_a_buildable_entry():
    entry = Scenario(
        "nav_copy",
        NavigationConfig,
        "marine_rl.envs.navigation:ShipNavigationEnv",
        channel="perfect",
        frames=10,
        num_envs=2,
        algos=("pid",),
    )
    try:
        assert register_scenario(entry) is entry and get_scenario("nav_copy") is entry
        run = build_run_config({"scenario": {"name": "nav_copy"}, "algo": {"name": "pid"}})
        assert run.scenario == NavigationConfig(name="nav_copy")
        assert (run.experiment.frames, run.experiment.num_envs) == (10, 2)
        message = one_line_error(
            build_run_config, {"scenario": {"name": "nav_copy"}, "algo": {"name": "maddpg"}}
        )
        assert "not available for scenario 'nav_copy': choose one of pid" in message
    finally:
        SCENARIOS.pop("nav_copy")


def test_the_config_layer_imports_without_torch():
    code = (
        "import sys, marine_rl.config.store, marine_rl.config.run, marine_rl.train, "
        "marine_rl.evaluate; "
        "print(sorted(m for m in ('torch', 'torchrl', 'tensordict') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


# ---- Hydra: the ConfigStore, composition, --cfg job --------------------------------------------
def test_every_schema_is_in_the_config_store():
    register_configs()
    store = ConfigStore.instance()
    assert {"config_schema.yaml", "evaluate_schema.yaml"} <= set(store.list(""))
    assert set(store.list("scenario")) == {f"{name}_schema.yaml" for name in SCENARIOS}
    assert set(store.list("algo")) == {f"{name}_schema.yaml" for name in ALGORITHMS}
    assert store.list("channel") == ["channel_schema.yaml"]


def test_the_yaml_files_are_thin():
    assert load_conf("scenario", "collision") == {}
    assert load_conf("algo", "maddpg") == {}
    assert load_conf("algo", "iddpg") == {"name": "iddpg"}
    assert load_conf("channel", "bsc") == {"name": "bsc", "p_e": 0.1}
    assert "choose one of awgn, blocked, bsc, perfect" in one_line_error(
        load_conf, "channel", "morse"
    )


def test_compose_run_resolves_what_cfg_job_prints(capsys):
    from marine_rl.train import preflight

    overrides = ["+scenario=navigation", "+algo=maddpg", "seed=7", "algo.lr_critic=0.02"]
    run = compose_run(overrides)
    assert isinstance(run, RunConfig) and run.seed == 7
    # None fields resolved from the scenario, given ones kept, the default channel filled in
    assert run.algo.lr_critic == 0.02 and run.algo.lr_actor == 2e-3
    assert run.algo.actor_hidden == [64, 64, 64] and run.algo.ou_sigma == 0.5
    assert run.channel == ChannelConfig("perfect")
    assert run.experiment == ExperimentConfig(frames=400_000, num_envs=64)
    with pytest.raises(SystemExit) as stop:
        preflight([*overrides, "--cfg", "job"])
    assert stop.value.code == 0
    printed = yaml.safe_load(capsys.readouterr().out)
    assert printed == run.to_dict()
    assert list(printed) == ["seed", "device", "scenario", "algo", "channel", "experiment"]
    # the raw composition still holds the None the run config resolves
    assert compose("config", overrides)["algo"]["lr_actor"] is None


def test_compose_groups_and_presets():
    raw = compose("config", ["+scenario=collision", "+algo=iddpg", "+channel=bsc"])
    assert raw["scenario"] == asdict(CollisionConfig())
    assert raw["algo"]["name"] == "iddpg" and raw["channel"] == asdict(ChannelConfig("bsc", 0.1))
    assert "hydra" not in raw
    smoke = compose_run(["+scenario=navigation", "+algo=pid", "+experiment=smoke"])
    assert smoke.experiment.frames == 1000 and smoke.experiment.progress is False
    evaluate = compose("evaluate", ["target=navigation_maddpg", "episodes=5"])
    assert from_mapping(EvaluateConfig, evaluate, "") == EvaluateConfig("navigation_maddpg", 5)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["scenario.bogus=1"], "scenario.bogus: Key 'bogus' not in 'NavigationConfig'"),
        (["+scenario.bogus=1"], "scenario.bogus is not a field of scenario: allowed"),
        (["bogus=1"], "Key 'bogus' not in 'RootConfig'"),
        (["scenario.goal_radius=far"], "scenario.goal_radius='far' must be a number"),
        (["algo.batch_size=1.5"], "algo.batch_size=1.5 must be an integer"),
        (["algo.actor_hidden=[8,x]"], "algo.actor_hidden[1]='x' must be an integer"),
        (["experiment.keep_best=maybe"], "experiment.keep_best='maybe': allowed true or false"),
        (["scenario.goal_radius=inf"], "scenario.goal_radius=inf must be a finite number"),
        (
            ["scenario.goal_radius=-3"],
            "scenario.goal_radius=-3.0 is out of range: allowed (0, inf)",
        ),
        (
            ["algo.bit_exploration=noise"],
            "algo.bit_exploration='noise' is unknown: choose one of ou, gumbel",
        ),
        (["+channel=bsc", "channel.p_e=2"], "channel.p_e=2.0 is out of range: allowed [0, 1]"),
        (["scenario=collision"], "write +scenario=collision"),
        (
            ["+channel=morse"],
            "channel='morse' is unknown: choose one of awgn, blocked, bsc, perfect",
        ),
    ],
)
def test_composition_errors_are_one_line_config_errors(overrides, message):
    got = one_line_error(compose_run, ["+scenario=navigation", "+algo=maddpg", *overrides])
    assert message in got, got


def test_check_groups():
    check_groups(["+scenario=collision", "+algo=maddpg,mappo", "experiment.frames=5", "-m"])
    check_groups(["+experiment=smoke", "seed=1"])
    assert "write +algo=pid" in one_line_error(check_groups, ["algo=pid"])
    assert "algo='ppo' is unknown" in one_line_error(check_groups, ["+algo=maddpg,ppo"])
    assert "experiment='huge' is unknown" in one_line_error(check_groups, ["+experiment=huge"])


# ---- sweeps: every value validated once ---------------------------------------------------------
def test_job_overrides_without_a_sweep_is_the_command_line():
    plain = ["+scenario=navigation", "+algo=pid", "seed=3"]
    assert job_overrides(plain) == [plain]
    assert job_overrides([]) == [[]]


def test_compose_jobs_equals_composing_each_job():
    # the fast path (a field value set on the first job's config) and the group path (composed)
    # two sweeps of one group's fields: setting the second must not leak into the first's job
    sweeps = ["seed=0,7", "scenario.goal_radius=2,3", "scenario.r_goal=5,6"]
    jobs = job_overrides(["+scenario=navigation", "+algo=maddpg", *sweeps])
    jobs.append(["+scenario=collision", "+algo=maddpg", "seed=0"])
    assert compose_jobs("config", jobs) == [compose("config", job) for job in jobs]
    # a value of the wrong type is refused as composition refuses it
    bad = [["+scenario=navigation", "seed=0"], ["+scenario=navigation", "seed=one"]]
    assert one_line_error(compose_jobs, "config", bad) == one_line_error(compose, "config", bad[1])


def test_job_overrides_tries_every_sweep_value_once():
    jobs = job_overrides(
        [
            "+scenario=navigation",
            "seed=0,1",
            "algo.gamma=0.9,0.99,0.5",
            "hydra/launcher=joblib",
            "hydra.launcher.n_jobs=2",
        ]
    )
    assert jobs == [
        ["+scenario=navigation", "seed=0", "algo.gamma=0.9"],
        ["+scenario=navigation", "algo.gamma=0.9", "seed=1"],
        ["+scenario=navigation", "seed=0", "algo.gamma=0.99"],
        ["+scenario=navigation", "seed=0", "algo.gamma=0.5"],
    ]  # 4 jobs, not the 6 of the product; Hydra's own overrides left to Hydra
    assert job_overrides(["+channel=bsc,awgn"]) == [["+channel=bsc"], ["+channel=awgn"]]
    assert job_overrides(["seed=range(0,3)"]) == [["seed=0"], ["seed=1"], ["seed=2"]]
    # a sampled sweep (interval) is the sweeper's: not expanded here
    assert job_overrides(["seed=1", "algo.gamma=interval(0.9,0.99)"]) == [["seed=1"]]
    assert "\n" not in one_line_error(job_overrides, ["seed=[1,"])


def test_a_bad_value_anywhere_in_a_sweep_is_found():
    base = ["+scenario=navigation", "+algo=maddpg", "seed=0,1"]
    for job in job_overrides([*base, "scenario.goal_radius=5,10"]):
        compose_run(job)
    jobs = job_overrides([*base, "scenario.goal_radius=5,10,-1"])
    messages = []
    for job in jobs:
        try:
            compose_run(job)
        except ConfigError as err:
            messages.append(str(err))
    assert messages == ["scenario.goal_radius=-1.0 is out of range: allowed (0, inf)"]
