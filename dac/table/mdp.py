"""The pairwise collision-avoidance MDP (SPEC section 1): sigma points, transition, reward.

State s = [rho m, theta rad, psi rad, v_own m/s, v_int m/s] in the ownship body frame.
Actions, in this order: SR, WR, MAINTAIN, WL, SL (advisory turn rates) and COC.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dac.core.config import check_tree, require
from dac.core.geometry import wrap_2pi

ACTION_NAMES = ("SR", "WR", "MAINTAIN", "WL", "SL", "COC")
N_ACTIONS = len(ACTION_NAMES)
COC = ACTION_NAMES.index("COC")


@dataclass(frozen=True)
class PairwiseModel:
    """Transition and reward of the pairwise MDP, every constant taken from `cfg.mdp`."""

    dt: float
    turn_rates: np.ndarray      # (5,) rad/s of SR..SL
    sigma_offsets: np.ndarray   # (11, 5): [d_turn rad/s, d_theta rad, d_psi rad, d_vown, d_vint]
    sigma_weights: np.ndarray   # (11,)
    coc_turn: float             # rad/s, COC's turn rate at a perturbed sigma point
    rho_max: float
    w_conflict: float
    w_a: float
    w_nmac: float
    w_rho: float
    rho_nmac: float
    discount: float

    @classmethod
    def from_config(cls, mdp_cfg, rho_max: float) -> PairwiseModel:
        check_tree(mdp_cfg, "mdp")
        rates = np.deg2rad(np.asarray(mdp_cfg.turn_rates_deg_s, dtype=float))
        require(rates.shape == (N_ACTIONS - 1,), "mdp.turn_rates_deg_s",
                f"needs {N_ACTIONS - 1} rates (SR, WR, MAINTAIN, WL, SL)",
                [float(r) for r in mdp_cfg.turn_rates_deg_s])
        noise = mdp_cfg.noise   # each weight's range: dac.core.config.RULES; their sum here
        require(abs(noise.w_nominal + 10 * noise.w_other - 1.0) < 1e-9, "mdp.noise.w_other",
                "w_nominal + 10 * w_other must be 1", noise.w_other)
        spread = np.array([np.deg2rad(noise.turn_deg_s), np.deg2rad(noise.theta_deg),
                           np.deg2rad(noise.psi_deg), noise.v_own, noise.v_int])
        offsets = np.zeros((11, 5))
        for q in range(5):
            offsets[1 + 2 * q, q] = spread[q]
            offsets[2 + 2 * q, q] = -spread[q]
        weights = np.full(11, float(noise.w_other))
        weights[0] = noise.w_nominal
        reward = mdp_cfg.reward
        gamma = mdp_cfg.solver.discount
        return cls(
            dt=float(mdp_cfg.dt), turn_rates=rates, sigma_offsets=offsets,
            sigma_weights=weights, coc_turn=np.deg2rad(noise.coc_turn_deg_s), rho_max=rho_max,
            w_conflict=float(reward.w_conflict), w_a=float(reward.w_a),
            w_nmac=float(reward.w_nmac), w_rho=float(reward.w_rho),
            rho_nmac=float(reward.rho_nmac), discount=float(gamma),
        )

    @property
    def normaliser(self) -> float:
        """Largest possible one-step penalty, so that a normalised reward lies in [-1, 0]."""
        max_rate_deg = float(np.max(np.abs(np.rad2deg(self.turn_rates))))
        return (self.w_conflict + self.w_a * max_rate_deg**2 + self.w_nmac
                + np.e * self.w_rho)

    def action_penalty(self) -> np.ndarray:
        """(6,) unnormalised conflict and manoeuvre penalty of each action (COC: 0)."""
        rate_deg = np.rad2deg(self.turn_rates)
        penalty = self.w_conflict + self.w_a * rate_deg**2
        return np.append(penalty, 0.0)

    def closeness(self, rho: np.ndarray) -> np.ndarray:
        """Unnormalised closeness and NMAC penalty at range `rho` (m), same shape as rho."""
        rho = np.asarray(rho, dtype=float)
        return (self.w_nmac * (rho < self.rho_nmac)
                + self.w_rho * np.exp(-(rho - self.rho_nmac) / self.rho_nmac))

    def reward(self, states: np.ndarray) -> np.ndarray:
        """Normalised reward (m, 6) of every action in states (m, 5)."""
        closeness = self.closeness(np.asarray(states)[:, 0])
        return -(closeness[:, None] + self.action_penalty()[None, :]) / self.normaliser

    def terminal_reward(self) -> np.ndarray:
        """(6,) normalised reward in the terminal state: conflict and manoeuvre terms only."""
        return -self.action_penalty() / self.normaliser

    def next_states(self, states: np.ndarray, action: int) -> tuple[np.ndarray, np.ndarray]:
        """Sigma-point successors (m, 11, 5) of states (m, 5) under `action`, and a mask of
        which ones leave the grid (next rho > rho_max) into the terminal state."""
        s = np.asarray(states, dtype=float)[:, None, :]
        off = self.sigma_offsets[None, :, :]
        if action == COC:
            turn = np.sign(off[..., 0]) * self.coc_turn
        else:
            turn = self.turn_rates[action] + off[..., 0]
        rho = s[..., 0]
        theta = s[..., 1] + off[..., 1]
        psi = s[..., 2] + off[..., 2]
        v_own = s[..., 3] + off[..., 3]
        v_int = s[..., 4] + off[..., 4]
        turn_angle = turn * self.dt
        # ownship turns, then moves along its new heading; the intruder flies straight
        step_own, step_int = v_own * self.dt, v_int * self.dt
        dx = rho * np.cos(theta) + step_int * np.cos(psi) - step_own * np.cos(turn_angle)
        dy = rho * np.sin(theta) + step_int * np.sin(psi) - step_own * np.sin(turn_angle)
        next_rho = np.hypot(dx, dy)
        next_theta = wrap_2pi(np.arctan2(dy, dx) - turn_angle)
        next_psi = wrap_2pi(psi - turn_angle)
        nxt = np.stack([next_rho, next_theta, next_psi, v_own, v_int], axis=-1)
        # a relative tolerance keeps successors that land on the outer ring by rounding alone
        # (mirror-image states must agree) on the grid
        return nxt, next_rho > self.rho_max * (1.0 + 1e-9)
