"""What the collision ships say: message norms against time and against the meeting point (X10).

Input: arrays from an evaluation rollout (``messages_from_rollout``): the message each ship sends
at each step ``[E, T, n, k]`` (the talking part of its action, in [-1, 1]), the ships' positions
``[E, T, n, 2]`` [m] and a mask of the steps inside each episode ``[E, T]``.

The meeting point P of an episode is the midpoint between the two ships at their closest approach,
and "before the meeting" means the steps before that closest approach (the paper's Fig. 4h, k, l).
"""

from __future__ import annotations

import numpy as np
import scipy.stats
import torch


def messages_from_rollout(rollout) -> dict[str, np.ndarray]:
    """``message`` [E, T, n, k], ``position`` [E, T, n, 2] and ``valid`` [E, T] of a collision
    rollout (steps after the first done are invalid)."""
    action = rollout.get(("ships", "action"))
    done = rollout.get(("next", "done"))[..., 0]
    after = torch.cumsum(done.long(), dim=1) - done.long()  # dones strictly before each step
    return {
        "message": action[..., 2:].clamp(-1.0, 1.0).numpy(),
        "position": rollout.get(("ships", "info", "position")).numpy(),
        "valid": (after == 0).numpy(),
    }


def analyse(message: np.ndarray, position: np.ndarray, valid: np.ndarray, grid: int = 31) -> dict:
    """Norm statistics of two-ship episodes; see the module docstring."""
    E, T = valid.shape
    norm = np.linalg.norm(message, axis=-1)  # [E, T, n]
    sep = np.linalg.norm(position[:, :, 0] - position[:, :, 1], axis=-1)  # [E, T]
    sep = np.where(valid, sep, np.inf)
    t_meet = sep.argmin(1)  # [E]
    rows = np.arange(E)
    meet = 0.5 * (position[rows, t_meet, 0] + position[rows, t_meet, 1])  # [E, 2]
    rel = position - meet[:, None, None, :]  # [E, T, n, 2]
    dist = np.linalg.norm(rel, axis=-1)  # [E, T, n]
    steps = np.arange(T)[None, :]
    before = valid & (steps < t_meet[:, None])  # [E, T]
    after = valid & (steps > t_meet[:, None])
    b = np.broadcast_to(before[..., None], norm.shape)
    a = np.broadcast_to(after[..., None], norm.shape)
    fit = scipy.stats.linregress(dist[b], norm[b])
    per_step = [
        float(norm[:, t][valid[:, t]].mean()) if valid[:, t].any() else float("nan")
        for t in range(T)
    ]
    extent = float(np.abs(rel[b]).max())
    edges = np.linspace(-extent, extent, grid + 1)
    total, _, _ = np.histogram2d(rel[b][:, 0], rel[b][:, 1], [edges, edges], weights=norm[b])
    count, _, _ = np.histogram2d(rel[b][:, 0], rel[b][:, 1], [edges, edges])
    with np.errstate(invalid="ignore"):
        grid_mean = total / count
    saturated = (np.abs(message) > 0.9).all(-1)  # every element near ±1
    return {
        "episodes": int(E),
        "norm_per_step": per_step,
        "regression_before_meeting": {
            "slope_per_m": float(fit.slope),
            "intercept": float(fit.intercept),
            "r": float(fit.rvalue),
            "p": float(fit.pvalue),
            "samples": int(b.sum()),
        },
        "norm_before_meeting_mean": float(norm[b].mean()),
        "norm_after_meeting_mean": float(norm[a].mean()) if a.any() else float("nan"),
        "saturated_after_meeting": float(saturated[a].mean()) if a.any() else float("nan"),
        "saturated_before_meeting": float(saturated[b].mean()),
        "grid_extent_m": extent,
        "grid_mean_norm": np.where(np.isfinite(grid_mean), grid_mean, np.nan).tolist(),
        "values_before_meeting": np.histogram(message[b], bins=20, range=(-1, 1))[0].tolist(),
        "values_after_meeting": np.histogram(message[a], bins=20, range=(-1, 1))[0].tolist(),
    }
