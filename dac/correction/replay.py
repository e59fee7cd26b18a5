"""Replay buffers: uniform (default) and proportional prioritized (Schaul et al. 2016).

A transition stores the network input and the low-fidelity Q row of both its states, so a
gradient update needs no Q-table lookups: (obs, q_lo, action, reward, next_obs, next_q_lo,
terminated). Truncated episodes are not terminal: their next state is bootstrapped.
"""

from __future__ import annotations

import numpy as np
import torch

from dac.cas.encoding import OBS_DIM
from dac.table.mdp import N_ACTIONS

FIELDS = ("obs", "q_lo", "action", "reward", "next_obs", "next_q_lo", "terminated")


class ReplayBuffer:
    """Fixed-size ring buffer sampled uniformly.

    The fields live side by side in one float32 array (an action index is exact in float32),
    so a batch is one gather of whole rows; `obs`, `q_lo`, ... are column views of it.
    """

    def __init__(self, capacity: int, rng: np.random.Generator, device: str = "cpu",
                 obs_dim: int = OBS_DIM):
        self.capacity = int(capacity)
        self.rng = rng
        self.device = torch.device(device)
        widths = {"obs": obs_dim, "q_lo": N_ACTIONS, "action": 1, "reward": 1,
                  "next_obs": obs_dim, "next_q_lo": N_ACTIONS, "terminated": 1}
        self.columns, col = {}, 0
        for f in FIELDS:
            self.columns[f] = slice(col, col + widths[f])
            col += widths[f]
        self.data = np.zeros((self.capacity, col), dtype=np.float32)
        for f in FIELDS:
            view = self.data[:, self.columns[f]]
            setattr(self, f, view if widths[f] > 1 else view[:, 0])
        self.pos = 0
        self.size = 0

    def __len__(self) -> int:
        return self.size

    def add(self, obs, q_lo, action, reward, next_obs, next_q_lo, terminated) -> np.ndarray:
        """Add a batch of transitions (leading axis = environments); returns their indices."""
        m = len(action)
        idx = (self.pos + np.arange(m)) % self.capacity
        self.obs[idx] = obs
        self.q_lo[idx] = q_lo
        self.action[idx] = action
        self.reward[idx] = reward
        self.next_obs[idx] = next_obs
        self.next_q_lo[idx] = next_q_lo
        self.terminated[idx] = terminated
        self.pos = int((self.pos + m) % self.capacity)
        self.size = min(self.size + m, self.capacity)
        return idx

    def _gather(self, idx: np.ndarray) -> dict:
        rows = torch.from_numpy(self.data[idx]).to(self.device)
        batch = {f: rows[:, self.columns[f]].contiguous() for f in FIELDS}
        for f in ("action", "reward", "terminated"):
            batch[f] = batch[f][:, 0]
        batch["action"] = batch["action"].long()
        batch["index"] = idx
        return batch

    def sample(self, batch_size: int) -> dict:
        """A batch of tensors keyed by FIELDS (+ "index", + "weight" of ones)."""
        idx = self.rng.integers(0, self.size, batch_size)
        batch = self._gather(idx)
        batch["weight"] = torch.ones(batch_size, device=self.device)
        return batch

    def update_priorities(self, idx: np.ndarray, td_error: np.ndarray) -> None:
        """Uniform replay ignores priorities."""

    # -- checkpointing -------------------------------------------------------------------
    def state_dict(self) -> dict:
        """The stored transitions (the filled part only), write position and RNG state."""
        state = {f: getattr(self, f)[:self.size].copy() for f in FIELDS}
        state["action"] = state["action"].astype(np.int64)
        state.update(pos=self.pos, size=self.size, capacity=self.capacity,
                     rng=self.rng.bit_generator.state)
        return state

    def load_state_dict(self, state: dict) -> None:
        if int(state["capacity"]) != self.capacity:
            raise ValueError(f"replay checkpoint holds capacity {state['capacity']}, "
                             f"correction.dqn.buffer_size is {self.capacity}")
        n = int(state["size"])
        for f in FIELDS:
            getattr(self, f)[:n] = state[f]
        self.pos, self.size = int(state["pos"]), n
        self.rng.bit_generator.state = state["rng"]


class PrioritizedReplayBuffer(ReplayBuffer):
    """Proportional prioritized replay over a vectorised sum tree.

    P(i) = p_i^alpha / sum_j p_j^alpha with p_i = |td error| + eps; importance weights
    (N P(i))^-beta, normalised by the largest weight in the batch.
    """

    def __init__(self, capacity: int, rng: np.random.Generator, device: str = "cpu",
                 alpha: float = 0.6, beta: float = 0.4, eps: float = 1e-6,
                 obs_dim: int = OBS_DIM):
        super().__init__(capacity, rng, device, obs_dim)
        self.alpha, self.beta, self.eps = float(alpha), float(beta), float(eps)
        self.leaves = 1 << int(np.ceil(np.log2(max(self.capacity, 2))))
        self.depth = int(np.log2(self.leaves))
        self.tree = np.zeros(2 * self.leaves)
        self.max_priority = 1.0

    def _set(self, idx: np.ndarray, value: np.ndarray) -> None:
        pos = np.asarray(idx) + self.leaves
        self.tree[pos] = value
        for _ in range(self.depth):
            pos = np.unique(pos // 2)
            self.tree[pos] = self.tree[2 * pos] + self.tree[2 * pos + 1]

    def add(self, *args) -> np.ndarray:
        idx = super().add(*args)
        self._set(idx, np.full(idx.size, self.max_priority**self.alpha))
        return idx

    def sample(self, batch_size: int) -> dict:
        total = self.tree[1]
        u = (np.arange(batch_size) + self.rng.random(batch_size)) * (total / batch_size)
        pos = np.ones(batch_size, dtype=np.int64)
        for _ in range(self.depth):
            left = 2 * pos
            right = u >= self.tree[left]
            u = u - self.tree[left] * right
            pos = left + right
        idx = np.minimum(pos - self.leaves, self.size - 1)
        prob = self.tree[idx + self.leaves] / total
        weight = (self.size * np.maximum(prob, 1e-12)) ** (-self.beta)
        batch = self._gather(idx)
        batch["weight"] = torch.as_tensor(weight / weight.max(), dtype=torch.float32,
                                          device=self.device)
        return batch

    def update_priorities(self, idx: np.ndarray, td_error: np.ndarray) -> None:
        p = np.abs(td_error) + self.eps
        self.max_priority = max(self.max_priority, float(p.max()))
        self._set(idx, p**self.alpha)

    def state_dict(self) -> dict:
        state = super().state_dict()
        state.update(tree=self.tree.copy(), max_priority=self.max_priority)
        return state

    def load_state_dict(self, state: dict) -> None:
        super().load_state_dict(state)
        self.tree[:] = state["tree"]
        self.max_priority = float(state["max_priority"])


def make_buffer(dqn_cfg, rng: np.random.Generator, device: str = "cpu",
                obs_dim: int = OBS_DIM) -> ReplayBuffer:
    """The buffer of `correction.dqn` for network inputs of `obs_dim` values
    (`Encoder.obs_dim`: 23 for the paper's encodings)."""
    if bool(dqn_cfg.prioritized):
        return PrioritizedReplayBuffer(int(dqn_cfg.buffer_size), rng, device,
                                       float(dqn_cfg.per_alpha), float(dqn_cfg.per_beta),
                                       float(dqn_cfg.per_eps), obs_dim)
    return ReplayBuffer(int(dqn_cfg.buffer_size), rng, device, obs_dim)
