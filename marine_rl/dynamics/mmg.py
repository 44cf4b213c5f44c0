"""Batched 3-DOF MMG standard model (Yasukawa & Yoshimura 2015) with rudder and propeller actuators.

Everything is elementwise over any leading batch shape (``[..., n_ships]``), pure torch, in the
dtype and on the device of the state. Frames: earth x north, y east, ψ clockwise from north;
body x forward, y starboard, origin at midship. δ > 0 turns the ship to starboard.

State layout, last dimension of size 8 (``STATE_FIELDS``):
``x, y`` [m], ``psi`` [rad], ``u, v`` [m/s] (surge, sway at midship), ``r`` [rad/s],
``delta`` [rad] (actual rudder angle), ``n`` [rev/s] (actual propeller revolutions).

Actuators between control updates: the rudder moves to its command at the rate limit and the
propeller follows its command with a first-order lag. Both have closed-form solutions, which the
RK4 stages evaluate at their own times, so the hull integration sees the exact actuator history.

Low speed: the MMG model is a cruising-speed model. Below ``LOW_SPEED`` the non-dimensional
velocities are formed with U clamped to ``LOW_SPEED`` and the resistance fades linearly to zero,
so the model stays finite and smooth at rest; at U ≥ ``LOW_SPEED`` it is the model as published.
Surge speed is kept ≥ 0 (the model is not valid astern).
"""

from __future__ import annotations

import math

import torch

from marine_rl.dynamics.params import ShipParams

STATE_FIELDS = ("x", "y", "psi", "u", "v", "r", "delta", "n")
X, Y, PSI, U, V, R, DELTA, N = range(8)
LOW_SPEED = 0.05  # m/s; see the module docstring


class MMG:
    """The MMG model of one ship profile, integrated by RK4 in substeps of at most ``dt`` [s]."""

    def __init__(self, params: ShipParams, dt: float = 0.25):
        if not dt > 0:
            raise ValueError(f"dt={dt!r} must be > 0 seconds")
        p = params
        self.params = p
        self.dt = float(dt)
        m = p.mass
        self._M11 = m + p.m_x
        self._M22 = m + p.m_y
        self._M23 = p.x_G * m
        self._M33 = p.I_zG + p.x_G**2 * m + p.J_z
        self._det = self._M22 * self._M33 - self._M23**2
        self._m_plus_my = m + p.m_y
        self._m_plus_mx = m + p.m_x
        self._xG_m = p.x_G * m
        self._half_rho_L_d = 0.5 * p.rho * p.L * p.d
        self._half_rho_L2_d = 0.5 * p.rho * p.L**2 * p.d
        self._thrust = (1.0 - p.t_P) * p.rho * p.D_p**2
        self._half_rho_AR_f = 0.5 * p.rho * p.A_R * p.f_alpha
        self._x_R = p.x_R_dash * p.L
        self._x_H = p.x_H_dash * p.L
        self._eta = p.eta
        self._8_over_pi = 8.0 / math.pi

    # ---- forces -------------------------------------------------------------------------------
    def accelerations(
        self,
        u: torch.Tensor,
        v: torch.Tensor,
        r: torch.Tensor,
        delta: torch.Tensor,
        n: torch.Tensor,
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(u̇ [m/s²], v̇_m [m/s²], ṙ [rad/s²]) from hull, propeller and rudder forces."""
        p = self.params
        speed = torch.sqrt(u * u + v * v)
        speed_c = speed.clamp(min=LOW_SPEED)
        v_d = v / speed_c  # v'
        r_d = r * p.L / speed_c  # r'
        beta = torch.atan2(-v, u)
        q = self._half_rho_L_d * speed_c * speed_c  # ½ρ L d U²

        # hull (resistance fades as U·max(U, LOW_SPEED) so it vanishes at rest)
        v2, r2 = v_d * v_d, r_d * r_d
        X_H = self._half_rho_L_d * (-p.R_0_dash) * speed * speed_c + q * (
            p.X_vv_dash * v2 + p.X_vr_dash * v_d * r_d + p.X_rr_dash * r2 + p.X_vvvv_dash * v2 * v2
        )
        Y_H = q * (
            p.Y_v_dash * v_d
            + p.Y_r_dash * r_d
            + p.Y_vvv_dash * v2 * v_d
            + p.Y_vvr_dash * v2 * r_d
            + p.Y_vrr_dash * v_d * r2
            + p.Y_rrr_dash * r2 * r_d
        )
        N_H = (q * p.L) * (
            p.N_v_dash * v_d
            + p.N_r_dash * r_d
            + p.N_vvv_dash * v2 * v_d
            + p.N_vvr_dash * v2 * r_d
            + p.N_vrr_dash * v_d * r2
            + p.N_rrr_dash * r2 * r_d
        )

        # propeller: wake in manoeuvring, thrust written without J so n = 0 is regular
        beta_P = beta - p.x_P_dash * r_d
        C_2 = torch.where(beta_P > 0, p.C_2_plus, p.C_2_minus)
        one_minus_wP = (1.0 - p.w_P0) * (
            1.0 + (1.0 - torch.exp(-p.C_1 * beta_P.abs())) * (C_2 - 1.0)
        )
        u_P = u * one_minus_wP
        nD = n * p.D_p
        KT_n2D2 = p.k_0 * nD * nD + p.k_1 * nD * u_P + p.k_2 * u_P * u_P  # K_T(J) n² D²
        X_P = self._thrust * KT_n2D2

        # rudder: Yasukawa's u_R multiplied through by u_P (u_P/J = nD), singularity-free at J = 0
        jet = torch.sqrt((u_P * u_P + self._8_over_pi * KT_n2D2).clamp(min=0.0))
        u_R = p.epsilon * torch.sqrt(
            (self._eta * (u_P + p.kappa * (jet - u_P)) ** 2 + (1.0 - self._eta) * u_P * u_P).clamp(
                min=0.0
            )
        )
        beta_R = beta - p.l_R_dash * r_d
        gamma_R = torch.where(beta_R < 0, p.gamma_R_minus, p.gamma_R_plus)
        v_R = speed * gamma_R * beta_R
        alpha_R = delta - torch.atan2(v_R, u_R)
        F_N = self._half_rho_AR_f * (u_R * u_R + v_R * v_R) * torch.sin(alpha_R)
        cos_d, sin_d = torch.cos(delta), torch.sin(delta)
        X_R = -(1.0 - p.t_R) * F_N * sin_d
        Y_R = -(1.0 + p.a_H) * F_N * cos_d
        N_R = -(self._x_R + p.a_H * self._x_H) * F_N * cos_d

        # equations of motion at midship, the 2×2 sway-yaw system solved in closed form
        X_tot = X_H + X_R + X_P
        Y_hat = Y_H + Y_R - self._m_plus_mx * u * r
        N_hat = N_H + N_R - self._xG_m * u * r
        du = (X_tot + self._m_plus_my * v * r + self._xG_m * r * r) / self._M11
        dv = (self._M33 * Y_hat - self._M23 * N_hat) / self._det
        dr = (self._M22 * N_hat - self._M23 * Y_hat) / self._det
        return du, dv, dr

    # ---- actuators ----------------------------------------------------------------------------
    def actuators_at(
        self,
        delta0: torch.Tensor,
        delta_cmd: torch.Tensor,
        n0: torch.Tensor,
        n_cmd: torch.Tensor,
        t: float,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Rudder [rad] and revolutions [rev/s] ``t`` seconds after the commands were set."""
        step = self.params.rudder_rate * t
        delta = delta0 + (delta_cmd - delta0).clamp(min=-step, max=step)
        T_n = self.params.T_n_s
        if T_n == 0.0:
            return delta, n_cmd.expand_as(n0)
        return delta, n_cmd + (n0 - n_cmd) * math.exp(-t / T_n)

    # ---- integration --------------------------------------------------------------------------
    def _rates(self, psi, u, v, r, delta, n):
        du, dv, dr = self.accelerations(u, v, r, delta, n)
        c, s = torch.cos(psi), torch.sin(psi)
        return u * c - v * s, u * s + v * c, r, du, dv, dr

    def _rk4(self, state: torch.Tensor, delta_cmd, n_cmd, h: float) -> torch.Tensor:
        x, y, psi, u, v, r, delta0, n0 = state.unbind(-1)
        d_half, n_half = self.actuators_at(delta0, delta_cmd, n0, n_cmd, 0.5 * h)
        d_end, n_end = self.actuators_at(delta0, delta_cmd, n0, n_cmd, h)
        y0 = (x, y, psi, u, v, r)
        k1 = self._rates(psi, u, v, r, delta0, n0)
        y1 = [a + 0.5 * h * k for a, k in zip(y0, k1, strict=True)]
        k2 = self._rates(y1[2], y1[3], y1[4], y1[5], d_half, n_half)
        y2 = [a + 0.5 * h * k for a, k in zip(y0, k2, strict=True)]
        k3 = self._rates(y2[2], y2[3], y2[4], y2[5], d_half, n_half)
        y3 = [a + h * k for a, k in zip(y0, k3, strict=True)]
        k4 = self._rates(y3[2], y3[3], y3[4], y3[5], d_end, n_end)
        out = [
            a + (h / 6.0) * (q1 + 2.0 * q2 + 2.0 * q3 + q4)
            for a, q1, q2, q3, q4 in zip(y0, k1, k2, k3, k4, strict=True)
        ]
        out[3] = out[3].clamp(min=0.0)  # never astern
        out[2] = torch.remainder(out[2] + math.pi, 2.0 * math.pi) - math.pi
        return torch.stack([*out, d_end, n_end], dim=-1)

    def step(
        self,
        state: torch.Tensor,
        delta_cmd: torch.Tensor,
        n_cmd: torch.Tensor,
        duration: float | None = None,
    ) -> torch.Tensor:
        """Advance ``state [..., 8]`` by ``duration`` seconds (default ``dt``) holding the commands.

        ``delta_cmd`` [rad] and ``n_cmd`` [rev/s] broadcast against ``state[..., 0]`` and are
        clipped to the profile's limits (±δ_max, [0, n_max]). The interval is split into the
        fewest equal RK4 substeps no longer than ``dt``.
        """
        p = self.params
        duration = self.dt if duration is None else float(duration)
        substeps = max(1, math.ceil(duration / self.dt - 1e-9))
        h = duration / substeps
        delta_cmd = delta_cmd.clamp(min=-p.delta_max, max=p.delta_max)
        n_cmd = n_cmd.clamp(min=0.0, max=p.n_max)
        for _ in range(substeps):
            state = self._rk4(state, delta_cmd, n_cmd, h)
        return state


def self_propulsion_revolutions(params: ShipParams, speed: float) -> float:
    """Propeller revolutions [rev/s] that hold a straight run at ``speed`` [m/s].

    Solves (1 − t_P) ρ D⁴ K_T(J) n² = ½ ρ L d U² R'_0 with u_P = U (1 − w_P0), a quadratic in n.
    """
    p = params
    u_P = speed * (1.0 - p.w_P0)
    a = (1.0 - p.t_P) * p.k_0 * p.D_p**4
    b = (1.0 - p.t_P) * p.k_1 * p.D_p**3 * u_P
    c = (1.0 - p.t_P) * p.k_2 * p.D_p**2 * u_P**2 - 0.5 * p.L * p.d * speed**2 * p.R_0_dash
    return (-b + math.sqrt(b * b - 4.0 * a * c)) / (2.0 * a)


def max_speed(params: ShipParams) -> float:
    """The straight-run speed [m/s] the propeller holds at its revolution limit ``n_max``."""
    low, high = 0.0, 1.0
    while self_propulsion_revolutions(params, high) < params.n_max and high < 1e3:
        low, high = high, 2 * high
    for _ in range(60):  # bisection: revolutions grow with speed
        mid = 0.5 * (low + high)
        low, high = (
            (mid, high)
            if self_propulsion_revolutions(params, mid) < params.n_max
            else (
                low,
                mid,
            )
        )
    return low


def initial_state(
    batch_shape: tuple[int, ...] | torch.Size,
    *,
    x: float | torch.Tensor = 0.0,
    y: float | torch.Tensor = 0.0,
    psi: float | torch.Tensor = 0.0,
    u: float | torch.Tensor = 0.0,
    n: float | torch.Tensor = 0.0,
    dtype: torch.dtype = torch.float32,
    device: torch.device | str | None = None,
) -> torch.Tensor:
    """A state ``[*batch_shape, 8]`` at rest or in a straight run (v = r = δ = 0)."""
    state = torch.zeros(*batch_shape, len(STATE_FIELDS), dtype=dtype, device=device)
    for idx, value in ((X, x), (Y, y), (PSI, psi), (U, u), (N, n)):
        state[..., idx] = torch.as_tensor(value, dtype=dtype, device=device)
    return state
