"""DQN with a deep correction (paper eq. "modified update rule"; SPEC section 3).

Read `train` top to bottom: seed, build the batch of environments, the networks and the
replay buffer, then loop: epsilon-greedy on the corrected value, step every environment,
store transitions, reset finished episodes, and every `train_freq` environment steps one
gradient step on the Huber TD loss

    y = r + gamma * (1 - terminated) * Qc(s', a*; theta_-),   a* = argmax_a Qc(s', a; theta)
    Qc(s, a; theta) = (1 - w_c) Q_lo(s, a) + w_c delta(s, a; theta)

(double Q: the online network picks a*, the target network values it), Adam, global
gradient-norm clipping, and a target-network copy every `target_update` environment steps.
Logged scalars (one row every `log_every` environment steps): episode return, length,
NMACs and arrivals per episode, alert fraction, TD loss, mean Q, epsilon, steps/s, updates/s.
"""

from __future__ import annotations

import copy
import csv
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import torch
import torch.nn.functional as F
from tqdm.auto import tqdm

from dac.config import require
from dac.correction.env import EnvParams, TrafficBatch
from dac.correction.network import CorrectionNet, corrected_q, save_network
from dac.correction.replay import make_buffer
from dac.mdp import N_ACTIONS

LOG_COLUMNS = ("step", "updates", "episodes", "episode_return", "episode_length",
               "nmac_per_episode", "arrival_rate", "alert_fraction", "td_loss", "q_mean",
               "epsilon", "steps_per_s", "updates_per_s", "wall_s")


def linear_schedule(start: float, end: float, duration: float, t: float) -> float:
    """Linear from `start` at t = 0 to `end` at t = duration, then flat."""
    if duration <= 0:
        return end
    return start + (end - start) * min(t / duration, 1.0)


def validate(dqn) -> None:
    for key in ("total_steps", "batch_size", "train_freq", "target_update", "buffer_size"):
        require(int(dqn[key]) > 0, f"correction.dqn.{key}", "must be a positive integer", dqn[key])
    require(int(dqn.learning_starts) >= 0, "correction.dqn.learning_starts", "must be >= 0",
            dqn.learning_starts)
    require(0 < float(dqn.discount) < 1, "correction.dqn.discount", "must lie in (0, 1)",
            dqn.discount)
    require(float(dqn.lr) > 0, "correction.dqn.lr", "must be > 0", dqn.lr)
    require(int(dqn.threads) >= 1, "correction.dqn.threads", "must be >= 1", dqn.threads)


def make_networks(dqn, device) -> tuple[CorrectionNet, CorrectionNet, torch.optim.Optimizer]:
    """Online network, its target copy and the Adam optimizer."""
    q_net = CorrectionNet(hidden=tuple(dqn.hidden), dueling=bool(dqn.dueling)).to(device)
    target = copy.deepcopy(q_net)
    # the fused Adam kernel is several times faster than the per-tensor loop on a small net
    optimizer = torch.optim.Adam(q_net.parameters(), lr=float(dqn.lr), eps=float(dqn.adam_eps),
                                 fused=True)
    return q_net, target, optimizer


def td_loss(batch: dict, q_net, target_net, w_c: float, gamma: float, double_q: bool,
            huber_delta: float) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Importance-weighted Huber TD loss on the corrected value; (loss, td error, Q(s, a))."""
    n = batch["obs"].shape[0]
    if double_q:
        # one pass of the online network over s and s' (s' only to choose a*)
        both = corrected_q(q_net, torch.cat([batch["obs"], batch["next_obs"]]),
                           torch.cat([batch["q_lo"], batch["next_q_lo"]]), w_c)
        q_all, chooser = both[:n], both[n:].detach()
    else:
        q_all = corrected_q(q_net, batch["obs"], batch["q_lo"], w_c)
    q_sa = q_all.gather(1, batch["action"][:, None]).squeeze(1)
    with torch.no_grad():
        next_target = corrected_q(target_net, batch["next_obs"], batch["next_q_lo"], w_c)
        if not double_q:
            chooser = next_target
        best = chooser.argmax(dim=1, keepdim=True)
        next_q = next_target.gather(1, best).squeeze(1)
        y = batch["reward"] + gamma * (1.0 - batch["terminated"]) * next_q
    td = y - q_sa
    loss = (batch["weight"] * F.huber_loss(q_sa, y, delta=huber_delta, reduction="none")).mean()
    return loss, td.detach(), q_sa.detach()


def gradient_step(batch, q_net, target_net, optimizer, dqn, w_c):
    """One optimiser step on a batch; returns (loss, mean Q(s, a), td errors)."""
    loss, td, q_sa = td_loss(batch, q_net, target_net, w_c, float(dqn.discount),
                             bool(dqn.double_q), float(dqn.huber_delta))
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    torch.nn.utils.clip_grad_norm_(q_net.parameters(), float(dqn.grad_clip))
    optimizer.step()
    return loss.item(), q_sa.mean().item(), td


@dataclass
class TrainResult:
    net: CorrectionNet
    log: pd.DataFrame
    steps: int
    updates: int
    wall_s: float
    buffer: object = None


def train(cfg, table, progress: bool = True, log_path: str | os.PathLike | None = None,
          checkpoint_path: str | os.PathLike | None = None) -> TrainResult:
    """Train the correction network of `cfg.correction` against the Q table `table`."""
    corr, dqn = cfg.correction, cfg.correction.dqn
    validate(dqn)
    w_c = float(corr.w_c)
    require(0.0 <= w_c <= 1.0, "correction.w_c", "must lie in [0, 1]", w_c)
    device = torch.device(str(cfg.device))
    torch.set_num_threads(int(dqn.threads))

    # -- seeding: one master seed, independent streams for env, exploration and replay
    seed = int(cfg.seed)
    torch.manual_seed(seed)
    env_rng, act_rng, buf_rng = (np.random.default_rng(s)
                                 for s in np.random.SeedSequence(seed).spawn(3))

    # -- environments, networks, replay
    params = EnvParams.from_config(cfg)
    n_envs = int(corr.env.n_envs)
    envs = TrafficBatch(params, table, n_envs, env_rng)
    q_net, target_net, optimizer = make_networks(dqn, device)
    buffer = make_buffer(dqn, buf_rng, str(device))

    total_steps = int(dqn.total_steps)
    n_iters = math.ceil(total_steps / n_envs)
    eps_steps = float(dqn.eps_fraction) * total_steps
    learning_starts, train_freq = int(dqn.learning_starts), int(dqn.train_freq)
    batch_size, target_update = int(dqn.batch_size), int(dqn.target_update)
    log_every = max(int(dqn.log_every), n_envs)
    ckpt_every = int(dqn.checkpoint_every)

    # -- episode bookkeeping
    ep_return = np.zeros(n_envs)
    ep_len = np.zeros(n_envs, dtype=np.int64)
    ep_nmac = np.zeros(n_envs, dtype=np.int64)
    ep_alert = np.zeros(n_envs, dtype=np.int64)
    finished: list[tuple] = []     # (return, length, nmac, arrived, alerts) since last log
    losses: list[float] = []
    q_means: list[float] = []
    rows: list[dict] = []
    log_file, writer = None, None
    if log_path is not None:
        Path(log_path).parent.mkdir(parents=True, exist_ok=True)
        log_file = open(log_path, "w", newline="")
        writer = csv.DictWriter(log_file, fieldnames=LOG_COLUMNS)
        writer.writeheader()

    envs.reset()
    obs, q_lo = envs.obs, envs.q_lo
    updates, update_credit = 0, 0.0
    t0 = t_log = time.perf_counter()
    step_log, upd_log = 0, 0
    bar = tqdm(total=total_steps, desc=f"train {corr.name}", unit="step", unit_scale=True,
               disable=not progress, mininterval=2.0)
    try:
        for it in range(n_iters):
            step = it * n_envs
            # 1. epsilon-greedy on the corrected value
            epsilon = linear_schedule(float(dqn.eps_start), float(dqn.eps_end), eps_steps, step)
            with torch.no_grad():
                q = corrected_q(q_net, torch.as_tensor(obs, device=device),
                                torch.as_tensor(q_lo, dtype=torch.float32, device=device), w_c)
                greedy = q.argmax(dim=1).cpu().numpy()
            explore = act_rng.random(n_envs) < epsilon
            actions = np.where(explore, act_rng.integers(0, N_ACTIONS, n_envs), greedy)

            # 2. step every environment, store the transitions
            reward, terminated, truncated, info = envs.step(actions)
            buffer.add(obs, q_lo, actions, reward, envs.obs, envs.q_lo, terminated)

            # 3. episode statistics; reset finished episodes
            ep_return += reward
            ep_len += 1
            ep_nmac += info["nmac"]
            ep_alert += info["alert"]
            done = terminated | truncated
            if done.any():
                for e in np.flatnonzero(done):
                    finished.append((ep_return[e], ep_len[e], ep_nmac[e], terminated[e],
                                     ep_alert[e]))
                ep_return[done] = 0.0
                ep_len[done] = 0
                ep_nmac[done] = 0
                ep_alert[done] = 0
                envs.reset(done)
            obs, q_lo = envs.obs, envs.q_lo

            # 4. learn: one gradient step per `train_freq` environment steps
            next_step = step + n_envs
            if next_step > learning_starts and len(buffer) >= batch_size:
                update_credit += n_envs / train_freq
                while update_credit >= 1.0:
                    batch = buffer.sample(batch_size)
                    loss, q_mean, td = gradient_step(batch, q_net, target_net, optimizer, dqn,
                                                     w_c)
                    buffer.update_priorities(batch["index"], td.cpu().numpy())
                    losses.append(loss)
                    q_means.append(q_mean)
                    updates += 1
                    update_credit -= 1.0
                if next_step // target_update > step // target_update:
                    target_net.load_state_dict(q_net.state_dict())

            # 5. log and checkpoint
            bar.update(n_envs)
            if next_step // log_every > step // log_every or it == n_iters - 1:
                now = time.perf_counter()
                row = _log_row(next_step, updates, finished, losses, q_means, epsilon,
                               (next_step - step_log) / max(now - t_log, 1e-9),
                               (updates - upd_log) / max(now - t_log, 1e-9), now - t0)
                rows.append(row)
                if writer is not None:
                    writer.writerow(row)
                    log_file.flush()
                bar.set_postfix(ret=f"{row['episode_return']:.2f}",
                                nmac=f"{row['nmac_per_episode']:.3f}",
                                loss=f"{row['td_loss']:.2e}", eps=f"{epsilon:.2f}",
                                refresh=False)
                finished, losses, q_means = [], [], []
                t_log, step_log, upd_log = now, next_step, updates
            if (ckpt_every > 0 and checkpoint_path is not None
                    and next_step // ckpt_every > step // ckpt_every):
                _checkpoint(q_net, checkpoint_path, {"steps": next_step, "updates": updates,
                                                     "complete": False})
    finally:
        bar.close()
        if log_file is not None:
            log_file.close()
    wall = time.perf_counter() - t0
    q_net.eval()
    return TrainResult(q_net, pd.DataFrame(rows, columns=LOG_COLUMNS), n_iters * n_envs,
                       updates, wall, buffer)


def _log_row(step, updates, finished, losses, q_means, epsilon, sps, ups, wall) -> dict:
    f = np.array(finished, dtype=float).reshape(-1, 5)
    n = f.shape[0]
    nan = float("nan")
    return {
        "step": int(step), "updates": int(updates), "episodes": int(n),
        "episode_return": float(f[:, 0].mean()) if n else nan,
        "episode_length": float(f[:, 1].mean()) if n else nan,
        "nmac_per_episode": float(f[:, 2].mean()) if n else nan,
        "arrival_rate": float(f[:, 3].mean()) if n else nan,
        "alert_fraction": float(f[:, 4].sum() / f[:, 1].sum()) if n else nan,
        "td_loss": float(np.mean(losses)) if losses else nan,
        "q_mean": float(np.mean(q_means)) if q_means else nan,
        "epsilon": float(epsilon), "steps_per_s": float(sps), "updates_per_s": float(ups),
        "wall_s": float(wall),
    }


def _checkpoint(net, path, extra) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    save_network(net, tmp, extra)
    os.replace(tmp, path)
