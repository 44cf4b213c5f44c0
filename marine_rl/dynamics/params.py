"""Ship profiles: MMG coefficients and actuator limits, loaded from ``conf/ship/<name>.yaml``.

A profile is data, validated by the schema below: every coefficient must be present, unknown keys
are rejected, and physical quantities must lie in their ranges. Values are SI (m, kg, s, rad)
except where the field name says ``_deg``, ``_rpm``; ``*_dash`` fields are MMG non-dimensional
("prime") values, normalised on L, d and U as in Yasukawa & Yoshimura (2015).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import yaml

from marine_rl.errors import ConfigError, check_range
from marine_rl.resources import CONF_DIR

SHIP_CONF_DIR = CONF_DIR / "ship"

_INF = math.inf
# field -> (low, high, low_inclusive, high_inclusive); fields not listed may take any finite value.
_RANGES: dict[str, tuple[float, float, bool, bool]] = {
    # sizes up to the largest ships afloat (≈ 460 m): beyond them the model means nothing
    "L": (0.0, 500.0, False, True),
    "B": (0.0, 100.0, False, True),
    "d": (0.0, 50.0, False, True),
    "displacement": (0.0, 1e6, False, True),
    "C_b": (0.0, 1.0, False, True),
    "k_zz_L": (0.0, _INF, False, False),
    "rho": (0.0, _INF, False, False),
    "m_x_dash": (0.0, _INF, True, False),
    "m_y_dash": (0.0, _INF, True, False),
    "J_z_dash": (0.0, _INF, True, False),
    "R_0_dash": (0.0, _INF, False, False),
    "D_p": (0.0, 20.0, False, True),
    "t_P": (0.0, 1.0, True, False),
    "w_P0": (0.0, 1.0, True, False),
    "k_0": (0.0, _INF, False, False),
    "C_1": (0.0, _INF, True, False),
    "C_2_plus": (0.0, _INF, False, False),
    "C_2_minus": (0.0, _INF, False, False),
    "A_R": (0.0, 500.0, False, True),
    "H_R": (0.0, 30.0, False, True),
    "t_R": (0.0, 1.0, True, False),
    "gamma_R_minus": (0.0, _INF, True, False),
    "gamma_R_plus": (0.0, _INF, True, False),
    "epsilon": (0.0, _INF, False, False),
    "kappa": (0.0, _INF, True, False),
    "f_alpha": (0.0, _INF, False, False),
    "delta_max_deg": (0.0, 90.0, False, False),
    "rudder_rate_deg_s": (0.0, 100.0, False, True),
    "n_max_rpm": (0.0, 1e5, False, True),
    "T_n_s": (0.0, _INF, True, False),
    "cruise_speed": (0.0, 30.0, False, True),
}


@dataclass(frozen=True)
class ShipParams:
    """One ship profile (``conf/ship/kvlcc2_l7.yaml`` gives the meaning and unit of each field)."""

    name: str
    L: float
    B: float
    d: float
    displacement: float
    x_G: float
    C_b: float
    k_zz_L: float
    rho: float
    m_x_dash: float
    m_y_dash: float
    J_z_dash: float
    R_0_dash: float
    X_vv_dash: float
    X_vr_dash: float
    X_rr_dash: float
    X_vvvv_dash: float
    Y_v_dash: float
    Y_r_dash: float
    Y_vvv_dash: float
    Y_vvr_dash: float
    Y_vrr_dash: float
    Y_rrr_dash: float
    N_v_dash: float
    N_r_dash: float
    N_vvv_dash: float
    N_vvr_dash: float
    N_vrr_dash: float
    N_rrr_dash: float
    D_p: float
    t_P: float
    w_P0: float
    k_0: float
    k_1: float
    k_2: float
    C_1: float
    C_2_plus: float
    C_2_minus: float
    x_P_dash: float
    A_R: float
    H_R: float
    t_R: float
    a_H: float
    x_H_dash: float
    x_R_dash: float
    gamma_R_minus: float
    gamma_R_plus: float
    l_R_dash: float
    epsilon: float
    kappa: float
    f_alpha: float
    delta_max_deg: float
    rudder_rate_deg_s: float
    n_max_rpm: float
    T_n_s: float
    cruise_speed: float  # service speed [m/s]: the velocity scale of the envs' observations

    # ---- construction -------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "ship") -> ShipParams:
        """Validate a mapping against the schema; raise :class:`ConfigError` naming the field."""
        if not isinstance(data, Mapping):
            raise ConfigError(
                f"{source}: expected a mapping of coefficients, got {type(data).__name__}"
            )
        names = [f.name for f in fields(cls)]
        missing = [n for n in names if n not in data]
        if missing:
            raise ConfigError(f"{source}: missing coefficient(s) {', '.join(missing)}")
        unknown = sorted(set(data) - set(names))
        if unknown:
            raise ConfigError(f"{source}: unknown key(s) {', '.join(unknown)}")
        values: dict[str, Any] = {"name": str(data["name"])}
        for n in names[1:]:
            v = data[n]
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise ConfigError(f"{source}.{n}={v!r} must be a number")
            v = float(v)
            if not math.isfinite(v):
                raise ConfigError(f"{source}.{n}={v!r} must be finite")
            if n in _RANGES:
                lo, hi, lo_inc, hi_inc = _RANGES[n]
                check_range(
                    f"{source}.{n}",
                    v,
                    lo,
                    None if hi == _INF else hi,
                    low_inclusive=lo_inc,
                    high_inclusive=hi_inc,
                )
            values[n] = v
        return cls(**values)

    @classmethod
    def load(cls, name_or_path: str | Path) -> ShipParams:
        """Load a profile by name (``usv7``, ``kvlcc2_l7``, …) or from a YAML file path."""
        path = Path(name_or_path)
        if path.suffix not in (".yaml", ".yml"):
            path = SHIP_CONF_DIR / f"{name_or_path}.yaml"
            if not path.is_file():
                raise ConfigError(
                    f"ship={str(name_or_path)!r} is unknown: choose one of "
                    f"{', '.join(available_profiles())} or give a path to a .yaml file"
                )
        elif not path.is_file():
            raise ConfigError(f"ship file {str(path)!r} does not exist")
        try:
            data = yaml.safe_load(path.read_text())
        except yaml.YAMLError as err:
            raise ConfigError(f"ship file {str(path)!r} is not valid YAML: {err}") from None
        return cls.from_dict(data, source=f"ship[{path.name}]")

    # ---- derived dimensional quantities -------------------------------------------------------
    @property
    def half_rho_L2_d(self) -> float:
        """½ρL²d [kg]: the mass scale of the non-dimensional coefficients."""
        return 0.5 * self.rho * self.L**2 * self.d

    @property
    def mass(self) -> float:
        """m = ρ∇ [kg]."""
        return self.rho * self.displacement

    @property
    def I_zG(self) -> float:
        """Yaw moment of inertia about the centre of gravity, m (k_zz L)² [kg m²]."""
        return self.mass * (self.k_zz_L * self.L) ** 2

    @property
    def m_x(self) -> float:
        """Surge added mass [kg]."""
        return self.m_x_dash * self.half_rho_L2_d

    @property
    def m_y(self) -> float:
        """Sway added mass [kg]."""
        return self.m_y_dash * self.half_rho_L2_d

    @property
    def J_z(self) -> float:
        """Yaw added moment of inertia [kg m²]."""
        return self.J_z_dash * 0.5 * self.rho * self.L**4 * self.d

    @property
    def eta(self) -> float:
        """Propeller diameter over rudder span, clipped at 1 (a propeller wider than the rudder)."""
        return min(self.D_p / self.H_R, 1.0)

    @property
    def delta_max(self) -> float:
        """Rudder limit [rad]."""
        return math.radians(self.delta_max_deg)

    @property
    def rudder_rate(self) -> float:
        """Rudder rate limit [rad/s]."""
        return math.radians(self.rudder_rate_deg_s)

    @property
    def n_max(self) -> float:
        """Propeller revolution limit [rev/s]."""
        return self.n_max_rpm / 60.0


def available_profiles() -> list[str]:
    """Names of the profiles shipped in ``conf/ship``."""
    return sorted(p.stem for p in SHIP_CONF_DIR.glob("*.yaml"))
