"""A PettingZoo ``ParallelEnv`` view of one ship env, for users of other frameworks.

:class:`ShipParallelEnv` builds the TorchRL env of a scenario with ``num_envs=1`` and talks numpy
and gymnasium spaces (float32 :class:`~gymnasium.spaces.Box`) to the outside:

- agents: ``speaker_0`` (navigation only), then ``ship_0``, ``ship_1``, …
- observations: the speaker sees ``("speaker", "observation")`` (one-hot target colour per ship);
  ship ``i`` sees the concatenation ``[observation, message_in]`` of its row of
  ``("ships", "observation")`` and ``("ships", "message_in")`` (own features first, then the
  received message), so ``obs[:obs_dim]`` is the env's ship observation and the rest the message.
- actions: ``Box(-1, 1)``: the speaker's message (k values); a navigation ship's
  ``[n_cmd, δ_cmd]``; a collision ship's ``[n_cmd, δ_cmd, message (k values)]``.
- rewards: the team reward, the same for every agent; terminations and truncations
  are the env's root flags, shared by all agents, so every agent leaves ``agents`` at the same
  step and ``agents`` is empty once the episode is over (call :meth:`reset`).
- infos: per ship, the entries of ``("ships", "info")`` as numpy (position, heading, distance,
  reached, …); ``{}`` for the speaker.
- :meth:`state`: the root ``"state"`` (for centralised critics), with ``state_space``.

Seeding: ``reset(seed=s)`` calls ``env.set_seed(s)`` before resetting, so the same seed and the
same actions give the same episode; ``reset()`` continues the env's random stream. An optional
``channel`` (a :mod:`marine_rl.comm` transform) is appended to the env; the received messages
then follow that channel (a BSC makes the speaker's / ships' messages bits).
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium
import numpy as np
import torch
from gymnasium.spaces import Box
from pettingzoo import ParallelEnv
from tensordict import TensorDictBase
from torchrl.data import Binary, Bounded, TensorSpec
from torchrl.envs import EnvBase, TransformedEnv
from torchrl.envs.transforms import Transform

from marine_rl import viz
from marine_rl.config.registry import get_scenario
from marine_rl.envs.base import ShipEnvBase


def _bounds(spec: TensorSpec) -> tuple[np.ndarray, np.ndarray]:
    """Elementwise (low, high) of a spec, as float32 arrays of its shape."""
    shape = tuple(spec.shape)
    if isinstance(spec, Bounded):
        low = spec.space.low.expand(shape).detach().cpu().numpy()
        high = spec.space.high.expand(shape).detach().cpu().numpy()
        return low.astype(np.float32), high.astype(np.float32)
    if isinstance(spec, Binary):
        return np.zeros(shape, np.float32), np.ones(shape, np.float32)
    return np.full(shape, -np.inf, np.float32), np.full(shape, np.inf, np.float32)


def _numpy(value: torch.Tensor) -> np.ndarray:
    """A tensor as numpy, float64 as float32."""
    array = value.numpy(force=True)
    return array.astype(np.float32) if array.dtype == np.float64 else array


class ShipParallelEnv(ParallelEnv):
    """PettingZoo parallel view of ``ShipNavigationEnv`` / ``ShipCollisionEnv`` (module docstring).

    Args:
        scenario: ``"navigation"`` or ``"collision"``.
        render_mode: ``None`` or ``"rgb_array"`` (:meth:`render` returns an ``[H, W, 3]`` uint8
            top view of the episode so far, drawn by :mod:`marine_rl.viz`).
        channel: optional channel transform appended to the env (default: perfect channel).
        **kwargs: passed to the env constructor (``n_ships``, ``seed``, ``max_steps``, …);
            ``num_envs`` is always 1.
    """

    metadata: ClassVar[dict[str, Any]] = {
        "name": "marine_rl_ships_v0",
        "render_modes": ["rgb_array"],
        "is_parallelizable": True,
        "render_fps": 4,
    }

    def __init__(
        self,
        scenario: str = "navigation",
        *,
        render_mode: str | None = None,
        channel: Transform | None = None,
        **kwargs: Any,
    ):
        env_class = get_scenario(scenario).env_class()
        if not issubclass(env_class, ShipEnvBase):
            raise ValueError(f"scenario={scenario!r} is not a ship scenario")
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode={render_mode!r}: choose None or 'rgb_array'")
        if "num_envs" in kwargs and kwargs.pop("num_envs") != 1:
            raise ValueError("num_envs: ShipParallelEnv is a view of one env, num_envs must be 1")
        if channel is not None:
            kwargs.setdefault("binary_messages", bool(getattr(channel, "binary", False)))
        self.scenario = scenario
        self.render_mode = render_mode
        base: EnvBase = env_class(num_envs=1, **kwargs)
        self.base_env = base
        if getattr(channel, "message_dim", 0) is None:  # AWGN: each sender's message alone
            channel.message_dim = base.message_dim
        self.env: EnvBase = base if channel is None else TransformedEnv(base, channel)
        self.metadata = {**type(self).metadata, "name": f"marine_rl_ships_{scenario}_v0"}

        self.n_ships = base.n_ships
        self.has_speaker = "speaker" in base.group_sizes
        ships = [f"ship_{i}" for i in range(self.n_ships)]
        self.possible_agents: list[str] = (["speaker_0"] if self.has_speaker else []) + ships
        self.agents: list[str] = []
        self._ship_agents = ships
        self._bare = channel is None and render_mode is None  # the path without TensorDicts
        self._action_shapes = {
            g: tuple(self.env.action_spec[g, "action"].shape) for g in base.group_sizes
        }
        self._build_spaces()
        self._td: TensorDictBase | dict | None = None  # the last step's entries
        self._frames: list[TensorDictBase] = []

    # ---- spaces -------------------------------------------------------------------------------
    def _build_spaces(self) -> None:
        obs_spec, act_spec = self.env.observation_spec, self.env.action_spec
        self.observation_spaces: dict[str, Box] = {}
        self.action_spaces: dict[str, Box] = {}
        if self.has_speaker:
            low, high = _bounds(obs_spec["speaker", "observation"])
            self.observation_spaces["speaker_0"] = Box(low[0, 0], high[0, 0], dtype=np.float32)
            low, high = _bounds(act_spec["speaker", "action"])
            self.action_spaces["speaker_0"] = Box(low[0, 0], high[0, 0], dtype=np.float32)
        obs_low, obs_high = _bounds(obs_spec["ships", "observation"])
        msg_low, msg_high = _bounds(obs_spec["ships", "message_in"])
        act_low, act_high = _bounds(act_spec["ships", "action"])
        self.ship_obs_dim = obs_low.shape[-1]
        for i in range(self.n_ships):
            self.observation_spaces[f"ship_{i}"] = Box(
                np.concatenate((obs_low[0, i], msg_low[0, i])),
                np.concatenate((obs_high[0, i], msg_high[0, i])),
                dtype=np.float32,
            )
            self.action_spaces[f"ship_{i}"] = Box(act_low[0, i], act_high[0, i], dtype=np.float32)
        low, high = _bounds(obs_spec["state"])
        self.state_space = Box(low[0], high[0], dtype=np.float32)

    def observation_space(self, agent: str) -> Box:
        """The agent's observation space (the same object at every call)."""
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> Box:
        """The agent's action space (the same object at every call)."""
        return self.action_spaces[agent]

    # ---- conversion ---------------------------------------------------------------------------
    def _observations(self, data) -> dict[str, np.ndarray]:
        """Per-agent observations of a step's entries (a TensorDict or nested dicts)."""
        out = {}
        if self.has_speaker:
            out["speaker_0"] = _numpy(data["speaker"]["observation"][0, 0]).astype(np.float32)
        ships = data["ships"]
        ship_obs = _numpy(torch.cat((ships["observation"][0], ships["message_in"][0]), dim=-1))
        ship_obs = ship_obs.astype(np.float32, copy=False)
        out.update(zip(self._ship_agents, ship_obs, strict=True))
        return out

    def _infos(self, data) -> dict[str, dict[str, Any]]:
        """Per-agent infos: each ship's row of every ``("ships", "info")`` entry (a row of a
        ``[n]`` entry is a numpy scalar)."""
        arrays = {key: _numpy(value)[0] for key, value in data["ships"]["info"].items()}
        out: dict[str, dict[str, Any]] = {"speaker_0": {}} if self.has_speaker else {}
        for i, agent in enumerate(self._ship_agents):
            out[agent] = {key: value[i] for key, value in arrays.items()}
        return out

    def _actions(self, actions: dict[str, Any]) -> dict[str, torch.Tensor]:
        if len(actions) != len(self.agents) or not all(a in actions for a in self.agents):
            missing = [a for a in self.agents if a not in actions]
            unknown = [a for a in actions if a not in self.agents]
            raise ValueError(
                f"actions must name every live agent {self.agents}: "
                f"missing {missing}, unknown {unknown}"
            )

        def array(agent: str) -> np.ndarray:
            shape = self.action_spaces[agent].shape
            value = np.asarray(actions[agent], dtype=np.float32)
            if value.shape != shape:
                raise ValueError(f"action of {agent} has shape {value.shape}, expected {shape}")
            return value

        dev, dtype = self.base_env.device, self.base_env.dtype
        ships = np.stack([array(agent) for agent in self._ship_agents])
        out = {}
        if self.has_speaker:
            speaker = torch.from_numpy(array("speaker_0")).to(device=dev, dtype=dtype)
            out["speaker"] = speaker.view(self._action_shapes["speaker"])
        ships = torch.from_numpy(ships).to(device=dev, dtype=dtype)
        out["ships"] = ships.view(self._action_shapes["ships"])
        return out

    def _frame(self, td: TensorDictBase) -> TensorDictBase:
        """What :meth:`render` needs of a state (kept only when rendering)."""
        keys = [("ships", "observation"), ("ships", "info"), ("speaker", "observation")]
        return td.select(*keys, strict=False).clone()

    # ---- PettingZoo API -----------------------------------------------------------------------
    def reset(
        self, seed: int | None = None, options: dict | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        """Start an episode; ``seed`` seeds the torch env first (same seed → same episode)."""
        if seed is not None:
            self.env.set_seed(int(seed))
            for i, agent in enumerate(self.possible_agents):
                self.action_spaces[agent].seed(int(seed) + i)
        if self._bare:
            self._td = self.base_env.reset_tensors()  # no channel, no frames: no TensorDicts
        else:
            self._td = self.env.reset()
            self._frames = [self._frame(self._td)] if self.render_mode is not None else []
        self.agents = list(self.possible_agents)
        return self._observations(self._td), self._infos(self._td)

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        """One control step of every agent; returns per-agent dicts
        (observations, rewards, terminations, truncations, infos)."""
        if self._td is None or not self.agents:
            raise RuntimeError("the episode is over (or never started): call reset() first")
        acts = self._actions(actions)
        if self._bare:
            nxt = self.base_env.step_tensors(acts)
        else:
            td = self._td.clone()
            for group, value in acts.items():
                td.set((group, "action"), value)
            nxt = self.env.step(td).get("next")
            if self.render_mode is not None:
                self._frames.append(self._frame(nxt))
        self._td = nxt
        team = nxt["ships"]["reward"][0, 0, 0].item()
        terminated = nxt["terminated"].item()  # [1, 1]: one env
        truncated = nxt["truncated"].item() and not terminated
        agents = list(self.agents)
        rewards = dict.fromkeys(agents, team)
        terminations = dict.fromkeys(agents, terminated)
        truncations = dict.fromkeys(agents, truncated)
        observations = self._observations(nxt)
        infos = self._infos(nxt)
        if terminated or truncated:
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def state(self) -> np.ndarray:
        """The global state (root ``"state"`` of the env) as float32."""
        if self._td is None:
            raise RuntimeError("call reset() before state()")
        return self._td["state"][0].detach().cpu().numpy().astype(np.float32)

    def render(self) -> np.ndarray | None:
        """``rgb_array``: an ``[H, W, 3]`` uint8 top view of the episode so far."""
        if self.render_mode is None:
            gymnasium.logger.warn("render() called with render_mode=None: nothing is drawn")
            return None
        if self._td is None:
            raise RuntimeError("call reset() before render()")
        frames = torch.stack(self._frames, dim=1)  # [1, T+1]: states only, no "next"
        extras = viz.env_extras(self.base_env)
        return viz.render_rgb(frames, self.scenario, params=self.base_env.params, **extras)

    def close(self) -> None:
        """Release the env."""
        self._frames = []
        self._td = None
        self.agents = []
