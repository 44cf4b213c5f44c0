"""X12 cross-check: openai/maddpg's algorithm in one file, outside the framework.

    python experiments/x12_reference_maddpg.py --seed 0 [--physics mpe2|openai] [--frames 1500000]
        --out runs/X12_reference/mpe2_s0.json
    python experiments/x12_reference_maddpg.py --collect runs/X12_reference/*.json

An independent, CleanRL-style transcription of Lowe et al.'s published trainer
(openai/maddpg ``maddpg/trainer/maddpg.py`` and ``experiments/train.py``) on mpe2's
``simple_speaker_listener_v4`` (continuous interface: the Gumbel-softmax sample itself is the
action, as in openai's MPE), so a failure of the framework's MADDPG can be told apart from a
property of the task. What it keeps from the reference, line by line:

- per agent a policy and a centralised critic, 2 × 64 ReLU, Glorot-uniform weights, zero biases
  (TensorFlow's dense-layer defaults); the critic sees every observation and every action;
- the action is the soft sample softmax(logits − log(−log U)); the actor loss is −Q with the
  agent's own action resampled and the others' from the buffer, plus 1e-3 · mean(logits²);
- Adam 1e-2 for both, each gradient clipped to norm 0.5 per tensor (``clip_by_norm``), γ 0.95,
  Polyak τ 0.01 for policy and critic targets, target actions sampled from the target policies;
- a 1e6 buffer, batch 1024, one update of every agent per 100 env steps once the buffer holds
  1024 · 25 transitions; 25-step episodes, no terminal flags (the time limit bootstraps);
- the shared reward: openai's env gives each agent the sum of the agents' rewards, 2 · (−d²).

``--physics``: ``openai`` integrates as openai's MPE does (velocity first, then position with the
new velocity); ``mpe2`` keeps mpe2's order (position with the old velocity, then velocity), in
which an action moves the listener one step later. Evaluation every ``--eval-every`` frames on
``--eval-episodes`` held-out episodes, for the sampled policy (what openai's benchmark runs) and
the mode (softmax of the logits); target reach is a final distance below 0.075 + 0.04, the
listener's and the landmark's radii (the discs touch); ``nearest_is_goal`` how often the landmark
the listener ends nearest to is its goal; ``openai_episode_reward`` the episode reward that
openai's ``train.py`` logs (both agents' shared reward 2 · (−d²) summed over agents and steps:
−4 Σ_t d_t²), the unit of Lowe et al.'s learning curves. Writes a JSON of the curve to
``--out`` and the final policies' weights beside it (``.pt``).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn

from marine_rl.envs.libs.mpe import make_mpe2_env

AGENTS = ("speaker_0", "listener_0")
RESULTS = Path(__file__).resolve().parent / "results"
REACH = 0.075 + 0.04


def make_envs(n: int, physics: str, seed: int) -> list:
    """``n`` mpe2 envs (``physics``: mpe2's integration order or openai's, velocity first:
    the one env helper taken from the framework, physics only)."""
    envs = []
    for i in range(n):
        env = make_mpe2_env(25, discrete_actions=False, integrator=physics)
        env.reset(seed=seed + i)
        envs.append(env)
    return envs


def mlp(n_in: int, n_out: int) -> nn.Sequential:
    net = nn.Sequential(
        nn.Linear(n_in, 64), nn.ReLU(), nn.Linear(64, 64), nn.ReLU(), nn.Linear(64, n_out)
    )
    for layer in net:
        if isinstance(layer, nn.Linear):
            nn.init.xavier_uniform_(layer.weight)
            nn.init.zeros_(layer.bias)
    return net


def soft_sample(logits: torch.Tensor) -> torch.Tensor:
    """openai's SoftCategoricalPd.sample: softmax(logits − log(−log U))."""
    u = torch.rand_like(logits)
    return torch.softmax(logits - torch.log(-torch.log(u)), dim=-1)


class Agent:
    """One agent's policy, critic, their targets and optimisers."""

    def __init__(self, obs_dim: int, act_dim: int, joint_dim: int, lr: float) -> None:
        self.pi, self.q = mlp(obs_dim, act_dim), mlp(joint_dim, 1)
        self.pi_t, self.q_t = mlp(obs_dim, act_dim), mlp(joint_dim, 1)
        self.pi_t.load_state_dict(self.pi.state_dict())
        self.q_t.load_state_dict(self.q.state_dict())
        self.pi_opt = torch.optim.Adam(self.pi.parameters(), lr=lr)
        self.q_opt = torch.optim.Adam(self.q.parameters(), lr=lr)


def clip_each(params, max_norm: float) -> None:
    """TensorFlow's per-tensor ``clip_by_norm``."""
    for p in params:
        if p.grad is not None:
            norm = p.grad.norm()
            if norm > max_norm:
                p.grad.mul_(max_norm / norm)


def polyak(net: nn.Module, target: nn.Module, tau: float) -> None:
    with torch.no_grad():
        for p, t in zip(net.parameters(), target.parameters(), strict=True):
            t.mul_(1 - tau).add_(p, alpha=tau)


def update(agents: list[Agent], batch: dict, args) -> None:
    """One openai update of every agent, each on its own sample of the buffer."""
    n = len(agents)
    size = batch["size"]
    for i, ag in enumerate(agents):
        idx = torch.randint(size, (args.batch,))
        obs = [batch["obs"][j][idx] for j in range(n)]
        act = [batch["act"][j][idx] for j in range(n)]
        nxt = [batch["next"][j][idx] for j in range(n)]
        rew = batch["rew"][i][idx]
        with torch.no_grad():
            nxt_act = [soft_sample(agents[j].pi_t(nxt[j])) for j in range(n)]
            q_next = ag.q_t(torch.cat(nxt + nxt_act, -1)).squeeze(-1)
            target = rew + args.gamma * q_next
        q = ag.q(torch.cat(obs + act, -1)).squeeze(-1)
        q_loss = (q - target).square().mean()
        ag.q_opt.zero_grad()
        q_loss.backward()
        clip_each(ag.q.parameters(), args.clip)
        ag.q_opt.step()

        logits = ag.pi(obs[i])
        act_in = list(act)
        act_in[i] = soft_sample(logits)
        pg_loss = -ag.q(torch.cat(obs + act_in, -1)).mean()
        loss = pg_loss + 1e-3 * logits.square().mean()
        ag.pi_opt.zero_grad()
        loss.backward()
        clip_each(ag.pi.parameters(), args.clip)
        ag.pi_opt.step()
        polyak(ag.pi, ag.pi_t, args.tau)
        polyak(ag.q, ag.q_t, args.tau)


def evaluate(policies: list[nn.Module], physics: str, episodes: int, seed: int, mode: str) -> dict:
    """Target reach and mean final distance over held-out episodes (env k seeded ``seed + k``)
    of the sampled policy or its mode."""
    envs = make_envs(episodes, physics, seed)
    gen = torch.Generator().manual_seed(seed)
    obs = [env.reset(seed=seed + k)[0] for k, env in enumerate(envs)]
    sq_distance = np.zeros(len(envs))  # Σ_t d_t² per episode
    for _ in range(25):
        acts = []
        with torch.no_grad():
            for i, name in enumerate(AGENTS):
                x = torch.as_tensor(np.stack([o[name] for o in obs]), dtype=torch.float32)
                logits = policies[i](x)
                if mode == "sample":
                    u = torch.rand(logits.shape, generator=gen)
                    acts.append(torch.softmax(logits - torch.log(-torch.log(u)), -1))
                else:
                    acts.append(torch.softmax(logits, -1))
        steps = [
            env.step({name: acts[i][k].numpy() for i, name in enumerate(AGENTS)})
            for k, env in enumerate(envs)
        ]
        obs = [step[0] for step in steps]
        sq_distance -= np.array([step[1]["listener_0"] for step in steps])
    final, nearest = [], []
    for env in envs:
        world = env.unwrapped.world
        speaker, listener = world.agents
        to = [np.linalg.norm(lm.state.p_pos - listener.state.p_pos) for lm in world.landmarks]
        final.append(float(np.linalg.norm(listener.state.p_pos - speaker.goal_b.state.p_pos)))
        nearest.append(world.landmarks[int(np.argmin(to))] is speaker.goal_b)
    final = np.array(final)
    return {
        "reach": float((final < REACH).mean()),
        "final_distance": float(final.mean()),
        "nearest_is_goal": float(np.mean(nearest)),
        # openai's train.py: each of the 2 agents gets the shared 2 · (−d²), summed over both
        "openai_episode_reward": float(-4.0 * sq_distance.mean()),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--physics", choices=("openai", "mpe2"), default="mpe2")
    ap.add_argument("--frames", type=int, default=1_500_000)
    ap.add_argument("--envs", type=int, default=10, help="envs stepped together (divides 100)")
    ap.add_argument("--lr", type=float, default=1e-2)
    ap.add_argument("--gamma", type=float, default=0.95)
    ap.add_argument("--tau", type=float, default=0.01)
    ap.add_argument("--batch", type=int, default=1024)
    ap.add_argument("--clip", type=float, default=0.5)
    ap.add_argument("--reward-scale", type=float, default=2.0, help="openai's shared sum: 2")
    ap.add_argument("--eval-every", type=int, default=100_000)
    ap.add_argument("--eval-episodes", type=int, default=500)
    ap.add_argument("--out", type=Path, default=None, help="the run's curve (.json), weights")
    ap.add_argument("--collect", type=Path, nargs="+", help="collect these runs' --out files")
    ap.add_argument("--final-episodes", type=int, default=1000)
    args = ap.parse_args()
    if args.collect:
        collect(args.collect, args.final_episodes)
        return
    if args.envs < 1 or 100 % args.envs:
        ap.error(f"--envs={args.envs}: allowed a divisor of 100 (one update per 100 env steps)")
    torch.manual_seed(args.seed)
    torch.set_num_threads(1)

    envs = make_envs(args.envs, args.physics, args.seed * 1000)
    obs = [env.reset(seed=args.seed * 1000 + k)[0] for k, env in enumerate(envs)]
    dims = [obs[0][a].shape[0] for a in AGENTS]
    acts = [envs[0].action_space(a).shape[0] for a in AGENTS]
    joint = sum(dims) + sum(acts)
    agents = [Agent(dims[i], acts[i], joint, args.lr) for i in range(len(AGENTS))]
    cap = 1_000_000
    buf = {
        "obs": [torch.zeros(cap, d) for d in dims],
        "next": [torch.zeros(cap, d) for d in dims],
        "act": [torch.zeros(cap, a) for a in acts],
        "rew": [torch.zeros(cap) for _ in AGENTS],
        "size": 0,
    }
    eval_seed = 10_000 + args.seed * 1000  # the curve's episodes; the final ones: 20 000 + …
    ptr, frames, step_in_ep = 0, 0, 0
    curve, t0 = [], time.time()
    while frames < args.frames:
        x = [torch.as_tensor(np.stack([o[a] for o in obs]), dtype=torch.float32) for a in AGENTS]
        with torch.no_grad():
            a_t = [soft_sample(agents[i].pi(x[i])) for i in range(len(AGENTS))]
        results = [
            env.step({a: a_t[i][k].numpy() for i, a in enumerate(AGENTS)})
            for k, env in enumerate(envs)
        ]
        nxt = [r[0] for r in results]
        rows = torch.arange(ptr, ptr + args.envs) % cap
        for i, a in enumerate(AGENTS):
            buf["obs"][i][rows] = x[i]
            buf["act"][i][rows] = a_t[i]
            buf["next"][i][rows] = torch.as_tensor(
                np.stack([o[a] for o in nxt]), dtype=torch.float32
            )
            # mpe2 gives each agent −d²; openai's env gives each the sum over agents
            buf["rew"][i][rows] = args.reward_scale * torch.tensor(
                [r[1][a] for r in results], dtype=torch.float32
            )
        ptr = (ptr + args.envs) % cap
        buf["size"] = min(buf["size"] + args.envs, cap)
        frames += args.envs
        step_in_ep += 1
        obs = nxt
        if step_in_ep == 25:
            obs = [env.reset()[0] for env in envs]
            step_in_ep = 0
        if frames % 100 == 0 and buf["size"] >= args.batch * 25:
            update(agents, buf, args)
        if frames % args.eval_every == 0 or frames >= args.frames:
            point = {"frames": frames, "wall_s": round(time.time() - t0, 1)}
            for mode in ("sample", "mode"):
                point[mode] = evaluate(
                    [ag.pi for ag in agents], args.physics, args.eval_episodes, eval_seed, mode
                )
            curve.append(point)
            print(json.dumps(point), flush=True)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        torch.save([ag.pi.state_dict() for ag in agents], args.out.with_suffix(".pt"))
        args.out.write_text(
            json.dumps(
                {"args": {k: str(v) for k, v in vars(args).items()}, "curve": curve}, indent=1
            )
        )


def collect(runs: list[Path], episodes: int) -> None:
    """Every run's curve and its final policies scored on ``episodes`` fresh held-out episodes
    (env k seeded 20 000 + 1000 · seed + k; a run without saved weights: its curve's last
    point), into ``experiments/results/X12_reference.json``."""
    out = {"runs": []}
    for run in sorted(runs):
        saved = json.loads(run.read_text())
        seed, physics = int(saved["args"]["seed"]), saved["args"]["physics"]
        entry = {"seed": seed, "physics": physics, "args": saved["args"], "curve": saved["curve"]}
        weights = run.with_suffix(".pt")
        if weights.is_file():
            policies = [mlp(3, 3), mlp(11, 5)]
            for net, state in zip(policies, torch.load(weights), strict=True):
                net.load_state_dict(state)
            entry["final"] = {
                mode: evaluate(policies, physics, episodes, 20_000 + 1000 * seed, mode)
                for mode in ("sample", "mode")
            }
            entry["final"]["episodes"] = episodes
        else:  # weights not kept: the last point of the curve
            last = saved["curve"][-1]
            entry["final"] = {"sample": last["sample"], "mode": last["mode"]}
            entry["final"]["episodes"] = int(saved["args"]["eval_episodes"])
        out["runs"].append(entry)
        print(run, json.dumps(entry["final"]))
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "X12_reference.json").write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
