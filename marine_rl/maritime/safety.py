"""A runtime safety layer between a collision policy and the env (evaluation only).

:class:`RudderSafetyFilter` is a TorchRL transform that edits the ships' rudder commands before
the env steps, as little as it can (a minimal-intervention filter):

1. Every ship predicts the next ``horizon`` seconds for a few rudder commands, its policy's and
   :data:`CANDIDATES`, each held over the horizon (:func:`commanded_paths`: a first-order yaw
   response fitted to the hull, speed kept), and the other ships under their policies' commands
   of this step (the filter sees every ship's action: it stands where a traffic service would).
2. A command is safe when no other ship comes closer than required: ``distance`` metres from a
   ship it gives way to (the env's COLREGs role in force; both ships in head-on and in an
   unlabelled pair), ``last_resort`` metres from one it stands on for (Rule 17(b): the stand-on
   ship acts once the give-way ship alone no longer clears it); a pair already closer than that
   must not get closer.
3. The policy's command stands when it is safe. Otherwise the ship takes the safe command
   nearest to it, turning only further to starboard unless every pair it is unsafe with is an
   overtaking one (Rules 14, 15, 17(c): no turn to port for a vessel in head-on or crossing);
   with no safe command, the allowed one that keeps the largest margin.

Propeller revolutions and messages pass unchanged. The filter reads the env's
``(group, "info")`` (positions, velocities, yaw rates, COLREGs labels), which policies must not
read: it is not part of the learned policy, and its numbers are reported apart from the
policy's (``python -m marine_rl.evaluate <model> safety=rudder``; RESULTS.md, F4). ``overrides``
and ``ship_steps`` count the ship-steps it changed and those it saw in the episodes an
evaluation scores: absent ships of a mixed fleet are left out, and so are envs a rollout steps
on after their episode ended (TorchRL's ``_step`` mask of ``break_when_all_done``). Every ship
decides on its own, assuming the others do what their policies ask: in dense fleets their
simultaneous changes can defeat that assumption (a second pass over the changed commands made
six-ship fleets collide more, not less).
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.envs import TransformedEnv
from torchrl.envs.transforms import Transform

from marine_rl.maritime.colregs import GIVE_WAY, Encounter

#: Index of the rudder command in a collision ship's action [n_cmd, δ_cmd, message...].
RUDDER = 1
#: Time between predicted positions [s].
PREDICTION_DT = 1.0
#: The rudder commands tried beside the policy's, in [-1, 1] (+1: hard to starboard).
CANDIDATES = (-1.0, -0.5, 0.0, 0.5, 1.0)
#: The course's response to a held rudder command c: the present rate of turn for YAW_DELAY
#: [s], then a first-order approach (time constant YAW_TAU [s]) to YAW_GAIN·|c|^YAW_EXPONENT·U/L
#: (sign of c), at constant speed U. Fitted to the sideways distance sailed by the KVLCC2 7 m
#: hull in the collision env from a straight run at 1.18 m/s, half revolutions, c = 0.25, 0.5,
#: 1 over 8-40 s (within 10% up to 32 s; the gain folds in the speed lost in the turn); the
#: test checks it against the env.
YAW_GAIN, YAW_EXPONENT, YAW_TAU, YAW_DELAY = 0.15, 0.6, 4.0, 3.0


def _sail(
    position: torch.Tensor, speed: torch.Tensor, course: torch.Tensor, dt: float
) -> torch.Tensor:
    """Positions ``[..., T, 2]`` from ``position [..., 2]`` at ``speed [..., 1]`` [m/s] along
    ``course [..., T]`` [rad] sampled every ``dt`` seconds (midpoint rule)."""
    middle = 0.5 * (course[..., 1:] + course[..., :-1])
    step = dt * speed.unsqueeze(-1) * torch.stack((middle.cos(), middle.sin()), -1)
    start = torch.zeros_like(step[..., :1, :])
    return position.unsqueeze(-2) + torch.cat((start, step), -2).cumsum(-2)


def _times(horizon: float, device: torch.device) -> torch.Tensor:
    return torch.arange(0.0, horizon + 1e-9, PREDICTION_DT, device=device)


def commanded_paths(
    position: torch.Tensor,
    velocity: torch.Tensor,
    yaw_rate: torch.Tensor,
    commands: torch.Tensor,
    horizon: float,
    length: float,
) -> torch.Tensor:
    """Every ship's positions ``[..., n, K, T, 2]`` under each of its rudder commands
    ``commands [..., n, K]`` held over ``horizon`` seconds: the course turns at the present yaw
    rate for YAW_DELAY, then approaches YAW_GAIN·|c|^YAW_EXPONENT·U/L with time constant YAW_TAU
    (module constants), speed U kept; ``length``: the hull's L [m]."""
    t = _times(horizon, position.device)
    speed = torch.linalg.vector_norm(velocity, dim=-1, keepdim=True)  # [..., n, 1]
    course = torch.atan2(velocity[..., 1], velocity[..., 0]).unsqueeze(-1)
    steady = commands.sign() * YAW_GAIN * commands.abs().pow(YAW_EXPONENT) * speed / length
    after = (t - YAW_DELAY).clamp(min=0.0)  # [T]
    lag = YAW_TAU * (1.0 - torch.exp(-after / YAW_TAU))  # ∫ e^(−s/τ) ds over the response
    r0 = yaw_rate[..., None, None]  # [..., n, 1, 1]
    steady = steady.unsqueeze(-1)  # [..., n, K, 1]
    turned = r0 * t.clamp(max=YAW_DELAY) + steady * (after - lag) + r0 * lag
    heading = course.unsqueeze(-1) + turned
    start = position.unsqueeze(-2).expand(*commands.shape, 2)
    return _sail(start, speed.unsqueeze(-1).expand(*commands.shape, 1), heading, PREDICTION_DT)


def choose_rudder(
    position: torch.Tensor,
    velocity: torch.Tensor,
    yaw_rate: torch.Tensor,
    encounter: torch.Tensor,
    gives_way: torch.Tensor,
    policy: torch.Tensor,
    *,
    distance: float,
    last_resort: float,
    horizon: float,
    length: float,
) -> tuple[torch.Tensor, torch.Tensor]:
    """``(command, changed)`` per ship ``[..., n]`` (module docstring): the rudder command the
    filter passes on and whether it differs from the policy's ``policy [..., n]``. Positions [m],
    earth-frame velocities [m/s] ``[..., n, 2]``; yaw rates [rad/s] ``[..., n]``; ``encounter``
    and ``gives_way`` (ship i keeps out of ship j's way) ``[..., n, n]``; ``distance``,
    ``last_resort``, ``length`` [m]; ``horizon`` [s]."""
    n = position.shape[-2]
    tried = torch.tensor(CANDIDATES, device=position.device, dtype=position.dtype)
    commands = torch.cat((policy.unsqueeze(-1), tried.expand(*policy.shape, -1)), -1)  # [.., n, K]
    own = commanded_paths(position, velocity, yaw_rate, commands, horizon, length)
    others = own[..., 0, :, :]  # every ship under its policy's command, [..., n, T, 2]
    # gap[..., i, k, j, t]: ship i under its command k from ship j under its policy's
    gap = torch.linalg.vector_norm(own.unsqueeze(-3) - others[..., None, None, :, :, :], dim=-1)
    self_pair = torch.eye(n, dtype=torch.bool, device=position.device)
    required = torch.where(gives_way, distance, last_resort).unsqueeze(-2)  # [..., n, 1, n]
    required = torch.minimum(required, gap[..., 0])  # already closer: get no closer
    pair_margin = torch.where(self_pair.unsqueeze(-2), torch.inf, gap.amin(-1) - required)
    margin = pair_margin.amin(-1)  # [..., n, K]
    safe = margin >= -1e-6
    unsafe_now = pair_margin[..., 0, :] < -1e-6  # [..., n, n] under the policy's command
    overtaking = encounter == int(Encounter.OVERTAKING)
    port_allowed = ~(unsafe_now & ~overtaking).any(-1, keepdim=True)
    allowed = (commands >= policy.unsqueeze(-1)) | port_allowed
    nearest = torch.where(safe & allowed, (commands - policy.unsqueeze(-1)).abs(), torch.inf)
    widest = torch.where(allowed, margin, -torch.inf)
    pick = torch.where(
        (safe & allowed).any(-1, keepdim=True),
        nearest.argmin(-1, keepdim=True),
        widest.argmax(-1, keepdim=True),
    )
    command = commands.gather(-1, pick).squeeze(-1)
    return command, ~safe[..., 0] & (command != policy)


class RudderSafetyFilter(Transform):
    """The rudder commands :func:`choose_rudder` picks, in place of the policy's.

    ``distance``: the closest approach kept from a ship it gives way to [m]; ``last_resort``:
    from one it stands on for [m]; ``horizon``: how far ahead [s]; ``length``: the hull's L
    [m]; ``group``: the ships' group in the env's tensordicts.
    """

    def __init__(
        self,
        distance: float,
        last_resort: float,
        horizon: float,
        length: float,
        group: str = "ships",
    ):
        super().__init__()
        if not 0 < last_resort <= distance or horizon <= 0 or length <= 0:
            raise ValueError(
                f"need 0 < last_resort ({last_resort} m) <= distance ({distance} m), horizon "
                f"({horizon} s) > 0 and length ({length} m) > 0"
            )
        self.distance, self.last_resort = float(distance), float(last_resort)
        self.horizon, self.length, self.group = float(horizon), float(length), group
        self.overrides = 0
        self.ship_steps = 0

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase:
        ships = tensordict.get(self.group)
        info = ships.get("info")
        encounter = info.get("encounter")
        action = ships.get("action")
        command, changed = choose_rudder(
            info.get("position"),
            info.get("velocity"),
            info.get("yaw_rate"),
            encounter,
            (info.get("role") == GIVE_WAY) | (encounter == int(Encounter.NONE)),
            action[..., RUDDER],
            distance=self.distance,
            last_resort=self.last_resort,
            horizon=self.horizon,
            length=self.length,
        )
        present = ships.get("present", None)
        if present is not None:
            changed = changed & present
        seen = torch.ones_like(changed) if present is None else present
        stepping = tensordict.get("_step", None)  # [*batch]: a rollout's envs not yet done
        if stepping is not None:
            seen = seen & stepping.reshape(*changed.shape[:-1], 1)
        self.overrides += int((changed & seen).sum())
        self.ship_steps += int(seen.sum())
        steered = action.clone()
        steered[..., RUDDER] = torch.where(changed, command, action[..., RUDDER])
        ships = ships.clone(recurse=False)  # the rollout keeps the policy's own action
        ships.set("action", steered)
        tensordict.set(self.group, ships)
        return tensordict

    @property
    def override_share(self) -> float:
        """The share of ship-steps it changed so far (0 before any step)."""
        return self.overrides / self.ship_steps if self.ship_steps else 0.0


def attach_safety_filter(
    env: TransformedEnv, distance_L: float, horizon: float
) -> RudderSafetyFilter:
    """Append a :class:`RudderSafetyFilter` to a collision ``env`` (``distance_L`` ship lengths
    from ships it gives way to, the env's collision distance as the last resort); return it."""
    base = env.base_env
    L = base.params.L
    distance = distance_L * L
    safety = RudderSafetyFilter(distance, min(base.collision_distance, distance), horizon, L)
    env.append_transform(safety)
    return safety
