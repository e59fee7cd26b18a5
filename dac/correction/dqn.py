"""DQN with a deep correction (paper eq. "modified update rule"; SPEC section 3).

Read `train` top to bottom (CleanRL's dqn.py is the model): seed, build the batch of
environments, the networks and the replay buffer (or load them all from the last checkpoint),
then one loop of numbered steps: 1. epsilon-greedy on the corrected value, 2. step every
environment, store the transitions, restart finished episodes (their statistics come out of
the environment's `info["episode"]`), 3. every `train_freq` environment steps one gradient
step on the Huber TD loss

    y = r + gamma * (1 - terminated) * Qc(s', a*; theta_-),   a* = argmax_a Qc(s', a; theta)
    Qc(s, a; theta) = (1 - w_c) Q_lo(s, a) + w_c delta(s, a; theta)
    (correction.target: sum trains Qc = Q_lo + delta instead, the authors' default)

(double Q: the online network picks a*, the target network values it), Adam, global
gradient-norm clipping, and a target-network copy every `target_update` environment steps.
4. log (`TrainLog`: one CSV row every `log_every` environment steps: episode return, length,
NMACs and arrivals per episode, alert fraction, TD loss, mean Q, epsilon, steps/s, updates/s)
and checkpoint. A checkpoint (every `checkpoint_every` steps) holds networks, target,
optimiser, replay buffer, the environments mid-episode, step, update credit and every RNG
state, so a resumed run is step for step the uninterrupted one (tests/test_correction.py).

Speed (benchmarks/training/bench_train.py; figures in docs/reproduce/benchmarks.md): every
config number is read once, before the loop (resolving an OmegaConf interpolation is slow, and
the old loop read six per gradient step); one torch thread (more only contend with the
simulations for the cores).
"""

from __future__ import annotations

import copy
import csv
import math
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import torch
import torch.nn.functional as F
from tqdm.auto import tqdm

from dac.core.artifacts import atomic_write
from dac.core.config import check_values, require
from dac.correction.airspace_env import AirspaceBatch
from dac.correction.env import EnvParams, TrafficBatch
from dac.correction.network import TARGETS, CorrectionNet, build_network, corrected_q
from dac.correction.replay import make_buffer
from dac.table.mdp import N_ACTIONS

LOG_COLUMNS = ("step", "updates", "episodes", "episode_return", "episode_length",
               "nmac_per_episode", "arrival_rate", "alert_fraction", "td_loss", "q_mean",
               "epsilon", "steps_per_s", "updates_per_s", "wall_s")


# the training environments (correction.env.kind): the paper's ring | the airspace itself
ENV_KINDS = ("ring", "airspace")


def linear_schedule(start: float, end: float, duration: float, t: float) -> float:
    """Linear from `start` at t = 0 to `end` at t = duration, then flat."""
    if duration <= 0:
        return end
    return start + (end - start) * min(t / duration, 1.0)


def make_networks(dqn, device, encoder=None
                  ) -> tuple[CorrectionNet, CorrectionNet, torch.optim.Optimizer]:
    """Online network (`dqn.network`, for the input of `encoder`; None: the paper's 23
    values), its target copy and the Adam optimizer."""
    q_net = build_network(dqn, encoder).to(device)
    target = copy.deepcopy(q_net)
    # the fused Adam kernel is several times faster than the per-tensor loop on a small net
    optimizer = torch.optim.Adam(q_net.parameters(), lr=float(dqn.lr), eps=float(dqn.adam_eps),
                                 fused=True)
    return q_net, target, optimizer


# how double Q's online network values s' to choose a*: joint (one pass over s and s'
# together, the gradient's products summed over both halves, s' adding zeros) | separate (s'
# in its own pass without gradient: the backward sums half the rows, about 7 % less per
# update, and the last bits of every gradient differ, so the networks do)
CHOOSERS = ("joint", "separate")


def td_loss(batch: dict, q_net, target_net, w_c: float, gamma: float, double_q: bool,
            huber_delta: float, target: str = "weighted", chooser: str = "joint"
            ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Importance-weighted Huber TD loss on the corrected value; (loss, td error, Q(s, a))."""
    n = batch["obs"].shape[0]
    if double_q and chooser == "joint":
        # one pass of the online network over s and s' (s' only to choose a*)
        both = corrected_q(q_net, torch.cat([batch["obs"], batch["next_obs"]]),
                           torch.cat([batch["q_lo"], batch["next_q_lo"]]), w_c, target)
        q_all, chooser_q = both[:n], both[n:].detach()
    else:
        q_all = corrected_q(q_net, batch["obs"], batch["q_lo"], w_c, target)
        if double_q:
            with torch.no_grad():
                chooser_q = corrected_q(q_net, batch["next_obs"], batch["next_q_lo"], w_c,
                                        target)
    q_sa = q_all.gather(1, batch["action"][:, None]).squeeze(1)
    with torch.no_grad():
        next_target = corrected_q(target_net, batch["next_obs"], batch["next_q_lo"], w_c,
                                  target)
        if not double_q:
            chooser_q = next_target
        best = chooser_q.argmax(dim=1, keepdim=True)
        next_q = next_target.gather(1, best).squeeze(1)
        y = batch["reward"] + gamma * (1.0 - batch["terminated"]) * next_q
    td = y - q_sa
    loss = (batch["weight"] * F.huber_loss(q_sa, y, delta=huber_delta, reduction="none")).mean()
    return loss, td.detach(), q_sa.detach()


class FusedAdamStep:
    """Global gradient-norm clipping and one step of a fused Adam, by the kernels that
    `clip_grad_norm_(foreach=True)` and `Adam(fused=True).step()` call, in the same order on
    the optimizer's own state tensors (and `zero_grad`): the same bits, without their per-call
    Python (device grouping, hooks, state checks), 0.2 of a 2.1 ms update here
    (tests/test_guards_dqn.py::test_fused_adam_step_is_the_optimizer_step_bit_for_bit).

    Any other case (a second parameter group, amsgrad, a non-fused Adam, a torch without
    `_fused_adam_`, a parameter without a gradient) takes the public calls. The first step
    always does: Adam builds its state there. Build it after loading a checkpoint (the
    state's tensors are replaced then); it reads them again at its first call.
    """

    def __init__(self, optimizer: torch.optim.Optimizer, params):
        self.optimizer = optimizer
        self.params = list(params)
        self._state = None

    def _direct(self) -> bool:
        groups = self.optimizer.param_groups
        if (not hasattr(torch, "_fused_adam_") or not isinstance(self.optimizer, torch.optim.Adam)
                or len(groups) != 1):
            return False
        g = groups[0]
        return (bool(g.get("fused")) and not g["amsgrad"] and not g["maximize"]
                and not g.get("capturable") and not g.get("differentiable")
                and not g.get("decoupled_weight_decay")
                and all(p in self.optimizer.state for p in self.params))

    def zero_grad(self) -> None:
        """`optimizer.zero_grad(set_to_none=True)` without its profiling wrapper."""
        for p in self.params:
            p.grad = None

    def __call__(self, grad_clip: float) -> None:
        grads = [p.grad for p in self.params]
        if self._state is None or any(g is None for g in grads):
            torch.nn.utils.clip_grad_norm_(self.params, grad_clip, foreach=True)
            self.optimizer.step()
            if self._direct():
                state = [self.optimizer.state[p] for p in self.params]
                self._state = ([s["exp_avg"] for s in state], [s["exp_avg_sq"] for s in state],
                               [s["step"] for s in state])
            return
        norms = torch._foreach_norm(grads, 2.0)
        total = torch.linalg.vector_norm(torch.stack(norms), 2.0)
        torch._foreach_mul_(grads, torch.clamp(grad_clip / (total + 1e-6), max=1.0))
        exp_avgs, exp_avg_sqs, steps = self._state
        g = self.optimizer.param_groups[0]
        torch._foreach_add_(steps, 1)
        torch._fused_adam_(self.params, grads, exp_avgs, exp_avg_sqs, [], steps,
                           amsgrad=False, lr=g["lr"], beta1=g["betas"][0], beta2=g["betas"][1],
                           weight_decay=g["weight_decay"], eps=g["eps"], maximize=False,
                           grad_scale=None, found_inf=None)


def gradient_step(batch, q_net, target_net, optimizer, w_c: float, gamma: float,
                  double_q: bool, huber_delta: float, grad_clip: float,
                  target: str = "weighted", chooser: str = "joint",
                  stepper: FusedAdamStep | None = None):
    """One optimiser step on a batch; returns (loss, mean Q(s, a), td errors as numpy).

    `stepper` (a `FusedAdamStep` of `optimizer`) clips and steps; without one, the public
    `clip_grad_norm_` and `optimizer.step()` do (the same bits)."""
    loss, td, q_sa = td_loss(batch, q_net, target_net, w_c, gamma, double_q, huber_delta,
                             target, chooser)
    if stepper is None:
        optimizer.zero_grad(set_to_none=True)
    else:
        stepper.zero_grad()
    loss.backward()
    if stepper is None:
        torch.nn.utils.clip_grad_norm_(q_net.parameters(), grad_clip, foreach=True)
        optimizer.step()
    else:
        stepper(grad_clip)
    return loss.item(), q_sa.mean().item(), td.cpu().numpy()


@dataclass
class TrainResult:
    net: CorrectionNet
    log: pd.DataFrame
    steps: int
    updates: int
    wall_s: float
    buffer: object = None
    resumed_from: int = 0      # environment step the run resumed at (0: a fresh start)


class TrainLog:
    """Episode and update statistics between log rows; one CSV row every `log_every` steps.

    Resuming appends to the CSV after dropping any rows written past the checkpoint.
    """

    def __init__(self, path, resume_step: int = 0):
        self.rows: list[dict] = []
        self._file = self._writer = None
        if path is not None:
            path = Path(path)
            path.parent.mkdir(parents=True, exist_ok=True)
            if resume_step and path.exists():
                old = pd.read_csv(path)
                self.rows = old[old["step"] <= resume_step].to_dict("records")
            self._file = open(path, "w", newline="")
            self._writer = csv.DictWriter(self._file, fieldnames=LOG_COLUMNS)
            self._writer.writeheader()
            self._writer.writerows(self.rows)
        self._reset()

    def _reset(self) -> None:
        self.episodes: list[np.ndarray] = []   # (k, 5) return, length, nmac, arrived, alerts
        self.losses: list[float] = []
        self.q_means: list[float] = []

    def episode_ends(self, info: dict) -> None:
        ep = info["episode"]
        if ep["r"].size:
            self.episodes.append(np.column_stack([ep["r"], ep["l"], ep["nmac"], ep["arrived"],
                                                  ep["alerts"]]).astype(float))

    def update(self, loss: float, q_mean: float) -> None:
        self.losses.append(loss)
        self.q_means.append(q_mean)

    def write(self, step, updates, epsilon, steps_per_s, updates_per_s, wall_s) -> dict:
        f = np.concatenate(self.episodes) if self.episodes else np.zeros((0, 5))
        n, nan = f.shape[0], float("nan")
        row = {
            "step": int(step), "updates": int(updates), "episodes": int(n),
            "episode_return": float(f[:, 0].mean()) if n else nan,
            "episode_length": float(f[:, 1].mean()) if n else nan,
            "nmac_per_episode": float(f[:, 2].mean()) if n else nan,
            "arrival_rate": float(f[:, 3].mean()) if n else nan,
            "alert_fraction": float(f[:, 4].sum() / f[:, 1].sum()) if n else nan,
            "td_loss": float(np.mean(self.losses)) if self.losses else nan,
            "q_mean": float(np.mean(self.q_means)) if self.q_means else nan,
            "epsilon": float(epsilon), "steps_per_s": float(steps_per_s),
            "updates_per_s": float(updates_per_s), "wall_s": float(wall_s),
        }
        self.rows.append(row)
        if self._writer is not None:
            self._writer.writerow(row)
            self._file.flush()
        self._reset()
        return row

    def frame(self) -> pd.DataFrame:
        return pd.DataFrame(self.rows, columns=LOG_COLUMNS)

    def close(self) -> None:
        if self._file is not None:
            self._file.close()


def train(cfg, table, progress: bool = True, log_path: str | os.PathLike | None = None,
          checkpoint_path: str | os.PathLike | None = None, checkpoint_key: dict | None = None,
          on_step: Callable[[int], None] | None = None) -> TrainResult:
    """Train the correction network of `cfg.correction` against the Q table `table`.

    With `checkpoint_path`, the whole training state (networks, optimiser, replay buffer,
    environments mid-episode, epsilon schedule position, step and every RNG) is written there
    every `correction.dqn.checkpoint_every` environment steps, and a run that finds a
    checkpoint written with the same `checkpoint_key` (the network key,
    `dac.correction.policy.network_key`) resumes from it: the resumed run is step-for-step
    the uninterrupted one. `on_step(step)` is called after every iteration (tests interrupt
    a run from it).
    """
    check_values(cfg)  # the rule table: every range of the correction, mdp and sim keys
    corr, dqn = cfg.correction, cfg.correction.dqn
    w_c = float(corr.w_c)
    target = str(corr.get("target", "weighted"))
    require(target in TARGETS, "correction.target", f"must be one of {', '.join(TARGETS)}",
            target)
    device = torch.device(str(cfg.device))
    torch.set_num_threads(int(dqn.threads))
    gamma, double_q, huber = float(dqn.discount), bool(dqn.double_q), float(dqn.huber_delta)
    chooser = str(dqn.get("chooser", "joint"))
    require(chooser in CHOOSERS, "correction.dqn.chooser", f"must be one of {', '.join(CHOOSERS)}",
            chooser)
    kind = str(corr.env.get("kind", "ring"))
    require(kind in ENV_KINDS, "correction.env.kind", f"must be one of {', '.join(ENV_KINDS)}",
            kind)
    # rows stepped per iteration: the ring's fixed environments; the airspace's airborne
    # aircraft (a number that changes, so the loop counts transitions, not iterations)
    n_envs = int(corr.env.n_envs)
    total_steps = int(dqn.total_steps)
    stop = math.ceil(total_steps / n_envs) * n_envs if kind == "ring" else total_steps
    eps_start, eps_end = float(dqn.eps_start), float(dqn.eps_end)
    eps_steps = float(dqn.eps_fraction) * total_steps
    grad_clip = float(dqn.grad_clip)
    learning_starts, train_freq = int(dqn.learning_starts), int(dqn.train_freq)
    batch_size, target_update = int(dqn.batch_size), int(dqn.target_update)
    log_every = max(int(dqn.log_every), n_envs)
    ckpt_every = int(dqn.checkpoint_every) if checkpoint_path is not None else 0

    # -- seeding: one master seed, independent streams for env, exploration and replay
    seed = int(cfg.seed)
    torch.manual_seed(seed)
    env_rng, act_rng, buf_rng = (np.random.default_rng(s)
                                 for s in np.random.SeedSequence(seed).spawn(3))
    envs = TrafficBatch(EnvParams.from_config(cfg), table, n_envs, env_rng) if kind == "ring" \
        else AirspaceBatch(cfg, table, env_rng)
    q_net, target_net, optimizer = make_networks(dqn, device, envs.p.encoder)
    buffer = make_buffer(dqn, buf_rng, str(device), envs.p.encoder.obs_dim)
    step0, updates, update_credit = 0, 0, 0.0
    envs.reset()
    if ckpt_every and checkpoint_key is None:
        raise ValueError("train: a checkpoint_path needs its checkpoint_key")
    state = TrainState(q_net, target_net, optimizer, buffer, envs, act_rng)
    resume = _load_checkpoint(checkpoint_path, checkpoint_key) if ckpt_every else None
    if resume is not None:
        state.load_state_dict(resume)
        envs = state.envs
        envs.table = table
        step0, updates, update_credit = state.step, state.updates, state.credit
    resumed_from = step0
    if resume is not None:   # said whether or not a progress bar shows it (a piped log)
        print(f"[resume] training {corr.name} seed={seed} resumes from its partial checkpoint "
              f"{checkpoint_path} at step {resumed_from:,} of {stop:,}",
              file=sys.stderr, flush=True)
    log = TrainLog(log_path, resumed_from)
    stepper = FusedAdamStep(optimizer, q_net.parameters())   # after the resume: its state

    t0 = t_log = time.perf_counter()
    step_log, upd_log = resumed_from, updates
    bar = tqdm(total=stop, initial=resumed_from, desc=f"train {corr.name}",
               unit="step", unit_scale=True, mininterval=2.0,
               disable=None if progress else True)   # None: only on a terminal
    try:
        step = step0                           # transitions before this iteration
        while step < stop:
            n_rows = envs.obs.shape[0]
            next_step = step + n_rows
            # 1. act: epsilon-greedy on the corrected value
            epsilon = linear_schedule(eps_start, eps_end, eps_steps, step)
            obs, q_lo = envs.obs, envs.q_lo
            with torch.no_grad():
                greedy = corrected_q(q_net, torch.as_tensor(obs, device=device),
                                     torch.as_tensor(q_lo, dtype=torch.float32, device=device),
                                     w_c, target).argmax(dim=1).cpu().numpy()
            explore = act_rng.random(n_rows) < epsilon
            actions = np.where(explore, act_rng.integers(0, N_ACTIONS, n_rows), greedy)

            # 2. step every environment, store the transitions, restart finished episodes
            reward, terminated, truncated, info = envs.step(actions)
            buffer.add(obs, q_lo, actions, reward, envs.next_obs, envs.next_q_lo, terminated)
            log.episode_ends(info)
            if info["_episode"].any() or info.get("window_end", False):
                envs.reset(info["_episode"])

            # 3. learn: one gradient step per `train_freq` environment steps, and a target
            #    copy every `target_update` steps
            if next_step > learning_starts and len(buffer) >= batch_size:
                update_credit += n_rows / train_freq
                while update_credit >= 1.0:
                    batch = buffer.sample(batch_size)
                    loss, q_mean, td = gradient_step(batch, q_net, target_net, optimizer, w_c,
                                                     gamma, double_q, huber, grad_clip,
                                                     target, chooser, stepper)
                    buffer.update_priorities(batch["index"], td)
                    log.update(loss, q_mean)
                    updates += 1
                    update_credit -= 1.0
                if next_step // target_update > step // target_update:
                    target_net.load_state_dict(q_net.state_dict())

            # 4. log, checkpoint
            bar.update(n_rows)
            if next_step // log_every > step // log_every or next_step >= stop:
                now = time.perf_counter()
                dt = max(now - t_log, 1e-9)
                row = log.write(next_step, updates, epsilon, (next_step - step_log) / dt,
                                (updates - upd_log) / dt, now - t0)
                bar.set_postfix(ret=f"{row['episode_return']:.2f}",
                                nmac=f"{row['nmac_per_episode']:.3f}",
                                loss=f"{row['td_loss']:.2e}", eps=f"{epsilon:.2f}",
                                refresh=False)
                t_log, step_log, upd_log = now, next_step, updates
            if ckpt_every and next_step // ckpt_every > step // ckpt_every \
                    and next_step < stop:
                state.envs, state.step, state.updates, state.credit = \
                    envs, next_step, updates, update_credit
                _save_checkpoint(checkpoint_path, checkpoint_key, state)
            if on_step is not None:
                on_step(next_step)
            step = next_step
    finally:
        bar.close()
        log.close()
    wall = time.perf_counter() - t0
    q_net.eval()
    return TrainResult(q_net, log.frame(), step, updates, wall, buffer,
                       resumed_from)


@dataclass
class TrainState:
    """Everything a resumed training needs to continue step for step: networks, optimiser,
    replay buffer, the environments mid-episode, the exploration RNG (and torch's), the
    transitions stepped so far, gradient updates so far and the update credit."""

    q_net: CorrectionNet
    target_net: CorrectionNet
    optimizer: torch.optim.Optimizer
    buffer: object
    envs: TrafficBatch | AirspaceBatch
    act_rng: np.random.Generator
    step: int = 0
    updates: int = 0
    credit: float = 0.0

    def state_dict(self) -> dict:
        return {"step": self.step, "updates": self.updates, "credit": self.credit,
                "q_net": self.q_net.state_dict(), "target_net": self.target_net.state_dict(),
                "optimizer": self.optimizer.state_dict(), "buffer": self.buffer.state_dict(),
                "envs": self.envs, "act_rng": self.act_rng.bit_generator.state,
                "torch_rng": torch.get_rng_state()}

    def load_state_dict(self, state: dict) -> None:
        """Restore from `state_dict()`'s output (the environments without their table)."""
        self.q_net.load_state_dict(state["q_net"])
        self.target_net.load_state_dict(state["target_net"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.buffer.load_state_dict(state["buffer"])
        self.envs = state["envs"]
        self.act_rng.bit_generator.state = state["act_rng"]
        torch.set_rng_state(state["torch_rng"])
        self.step, self.updates = int(state["step"]), int(state["updates"])
        self.credit = float(state["credit"])


def _save_checkpoint(path, key: dict, state: TrainState) -> None:
    """The training state and the key it resumes under, written atomically."""
    with atomic_write(path) as tmp:
        torch.save({"key": key, **state.state_dict()}, tmp)


def _load_checkpoint(path, key: dict) -> dict | None:
    """The training state at `path` if it exists and was written by the same configuration."""
    if path is None or not Path(path).exists():
        return None
    try:
        state = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as err:
        _restart_note(path, f"damaged checkpoint ({type(err).__name__})")
        return None
    if not isinstance(state, dict) or state.get("key") != key:
        _restart_note(path, "checkpoint of another configuration")
        return None
    return state


def _restart_note(path, why: str) -> None:
    import sys

    print(f"[note] {path}: {why}; training restarts from step 0", file=sys.stderr, flush=True)
