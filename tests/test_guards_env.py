"""Guards of the training environment's intruders and NMAC count (docs/reference/testing.md)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from dac.core.config import compose
from dac.core.geometry import relative_state
from dac.correction.env import EnvParams, TrafficBatch
from dac.table.mdp import COC


class BearingTable:
    """Q rows whose best action depends on the bearing and whose max falls with closeness:
    q[a] = -1000 / rho + 0.01 cos(theta - a)."""

    q_terminal = np.zeros(6)

    def q_values(self, states):
        s = np.asarray(states, dtype=float).reshape(-1, 5)
        return -1000.0 / s[:, :1] + 0.01 * np.cos(s[:, 1:2] - np.arange(6.0))


class FixedRow:
    def __init__(self, row):
        self.q_terminal = np.asarray(row, dtype=float)

    def q_values(self, states):
        return np.tile(self.q_terminal, (np.asarray(states).reshape(-1, 5).shape[0], 1))


def batch(overrides, table, n_envs, seed=0):
    cfg = compose(["experiment=correction_smoke"] + overrides)
    env = TrafficBatch(EnvParams.from_config(cfg), table, n_envs, np.random.default_rng(seed))
    env.reset()
    return env


def test_greedy_intruder_is_vicas_against_its_lowest_max_q_neighbour():
    """Brute force over every intruder and every neighbour (ownship included) in range."""
    env = batch(["correction.env.intruder_policy=greedy", "correction.env.n_intruders.min=4",
                 "correction.env.n_intruders.max=4"], BearingTable(), 30)
    rng = np.random.default_rng(5)
    env.int_xy = rng.uniform(-700, 700, size=env.int_xy.shape)
    env.int_h = rng.uniform(0, 2 * np.pi, size=env.int_h.shape)
    adv = env.intruder_advisories()
    p, tab = env.p, env.table
    expect = np.full(adv.shape, COC)
    picked_not_nearest_max = 0
    for e in range(env.E):
        xy = np.vstack([env.int_xy[e], env.own_xy[e][None]])
        h = np.append(env.int_h[e], env.own_h[e])
        v = np.append(env.int_v[e], p.own_speed)
        for k in np.flatnonzero(env.alive[e]):
            best_row, best_max, maxes = None, np.inf, []
            for j in range(env.K + 1):
                if j == k or (j < env.K and not env.alive[e, j]):
                    continue
                if np.hypot(*(xy[j] - xy[k])) > p.sensing_range:
                    continue
                s = relative_state(xy[k][None], h[k:k + 1], v[k:k + 1], xy[j][None],
                                   h[j:j + 1], v[j:j + 1])
                row = tab.q_values(s)[0]
                maxes.append(row.max())
                if row.max() < best_max:
                    best_row, best_max = row, row.max()
            if best_row is not None:
                expect[e, k] = int(np.argmax(best_row))
                picked_not_nearest_max += len(maxes) > 1
    assert picked_not_nearest_max > 50        # most intruders chose among several
    np.testing.assert_array_equal(adv, expect)


def test_softmax_intruder_divides_by_the_temperature():
    """One intruder beside each ownship, every Q row (0, .5, 1, .25, -.5, .75): the advisory
    frequencies over 6000 environments follow softmax(q / T) at T = 0.5 (chi-square, fixed
    seed), which differs clearly from softmax(q * T)."""
    row = np.array([0.0, 0.5, 1.0, 0.25, -0.5, 0.75])
    env = batch(["correction.env.intruder_policy=softmax", "correction.env.n_intruders.min=1",
                 "correction.env.n_intruders.max=1", "correction.env.softmax_temperature=0.5"],
                FixedRow(row), 6000, seed=1)
    env.int_xy = env.own_xy[:, None] + np.array([300.0, 0.0])
    counts = np.bincount(env.intruder_advisories()[:, 0], minlength=6)
    p = np.exp(row / 0.5) / np.exp(row / 0.5).sum()
    assert stats.chisquare(counts, counts.sum() * p).pvalue > 1e-3
    wrong = np.exp(row * 0.5) / np.exp(row * 0.5).sum()
    assert stats.chisquare(counts, counts.sum() * wrong).pvalue < 1e-12


def test_env_nmac_count_sums_the_close_intruders():
    """Environments with 0, 1, 2 and 3 intruders inside the NMAC radius, all flying with the
    ownship: the step's NMAC count is that number (pair-steps), and the episode tally adds."""
    env = batch(["correction.env.n_intruders.min=3", "correction.env.n_intruders.max=3"],
                FixedRow(np.zeros(6)), 4)
    rho = float(env.p.rho_nmac)
    for e in range(4):
        for k in range(3):
            near = k < e
            off = np.array([0.3 * rho * (k + 1) / 3, 0.0]) if near else np.array([0, 900.0])
            env.int_xy[e, k] = env.own_xy[e] + off
            env.int_h[e, k] = env.own_h[e]
            env.int_v[e, k] = env.p.own_speed
            env.int_goal[e, k] = env.dest[e] + off
    _, _, _, info = env.step(np.full(4, COC))
    assert info["nmac"].tolist() == [0, 1, 2, 3]
    _, _, _, info = env.step(np.full(4, COC))
    assert env.ep_nmac.tolist() == [0, 2, 4, 6]
    assert pytest.approx(info["nmac"].sum()) == 6


# -- survivors of the sampled mutmut run (docs/reference/testing.md) -------------------------------

def test_reward_of_an_environment_ignores_the_other_environments_intruders():
    """Environments are independent: the reward of a clear environment is the same alone
    and batched beside one whose intruder sits inside the NMAC radius (whose own reward
    carries that closeness)."""
    from dac.cas.encoding import N_SLOTS, SLOT_DIM
    from dac.correction.env import correction_reward

    p = EnvParams.from_config(compose(["experiment=correction_smoke"]))
    slots = np.zeros((2, N_SLOTS, SLOT_DIM))
    present = np.zeros((2, N_SLOTS), dtype=bool)
    slots[1, 0] = [0.5 * p.rho_nmac, 0.0, np.pi, 50.0, 50.0]
    present[1, 0] = True
    dest = np.array([[0.2, 5000.0, 5050.0], [0.2, 5000.0, 5050.0]])
    actions = np.array([COC, COC])
    both, _ = correction_reward(p, actions, slots, present, dest)
    alone, _ = correction_reward(p, actions[:1], slots[:1], present[:1], dest[:1])
    assert both[0] == pytest.approx(alone[0])
    close = p.reward_model.closeness(np.array([0.5 * p.rho_nmac]))[0] / N_SLOTS
    assert close > 0
    assert both[1] == pytest.approx(alone[0] - close / p.normaliser)


def test_observations_stay_inside_the_observation_space():
    """Every observation of a COC-flown episode (the ownship closing on its destination, so
    the previous-distance input falls below 1) lies in `observation_space`."""
    from dac.correction.env import make_env

    env = make_env(compose(["experiment=correction_smoke"]), FixedRow(np.zeros(6)))
    obs, _ = env.reset(seed=3)
    seen = [obs]
    for _ in range(20):
        seen.append(env.step(COC)[0])
    assert seen[-1][-1] < 1.0
    assert all(env.observation_space.contains(o) for o in seen)


def test_bad_intruder_policy_is_refused_naming_the_key():
    from dac.core.config import ConfigError

    cfg = compose(["experiment=correction_smoke", "correction.env.intruder_policy=random"])
    with pytest.raises(ConfigError, match=r"^correction\.env\.intruder_policy='random'"):
        EnvParams.from_config(cfg)


def test_reset_headings_are_uniform_on_the_circle():
    """Episode start: heading uniform on [0, 2 pi) (Kolmogorov-Smirnov, fixed seed) and the
    destination dest_range ahead on it."""
    env = batch([], FixedRow(np.zeros(6)), 2000, seed=4)
    assert stats.kstest(env.own_h, stats.uniform(0.0, 2 * np.pi).cdf).pvalue > 1e-3
    ahead = env.p.dest_range * np.column_stack([np.cos(env.own_h), np.sin(env.own_h)])
    np.testing.assert_allclose(env.dest, ahead, atol=1e-6)


def test_episode_is_truncated_after_exactly_max_steps():
    """max_steps = 5 with the destination out of reach: steps 1-4 go on, step 5 truncates
    (episode length 5), never terminated."""
    env = batch(["correction.env.max_steps=5"], FixedRow(np.zeros(6)), 3)
    for t in range(1, 6):
        _, terminated, truncated, info = env.step(np.full(3, COC))
        assert not terminated.any()
        assert truncated.tolist() == [t == 5] * 3
    assert info["episode"]["l"].tolist() == [5, 5, 5]


# -- survivors of the second sampled mutmut run (seed 1) ---------------------------------------

def test_short_episode_observations_stay_inside_the_observation_space():
    """max_steps = 1: the flight term of the distance bound (50 m) is below arrival_radius
    (120 m), yet the reset observation (distance = dest_range) and the one after the step
    lie in `observation_space`; the bound covers the farthest reachable distance,
    dest_range + max_steps * own_speed * dt (triangle inequality)."""
    from dac.correction.env import make_env

    env = make_env(compose(["experiment=correction_smoke", "correction.env.max_steps=1"]),
                   FixedRow(np.zeros(6)))
    p = env.params
    obs, _ = env.reset(seed=0)
    after = env.step(COC)[0]
    assert obs[-2] == pytest.approx(1.0)                  # dest_range / dest_scale
    assert env.observation_space.contains(obs) and env.observation_space.contains(after)
    reach = (p.dest_range + p.max_steps * p.own_speed * p.dt) / p.encoder.dest_scale
    assert np.all(env.observation_space.high[-2:] >= np.float32(reach))


@pytest.mark.parametrize("override, pattern", [
    (["correction.env.ring_radius=900"],
     r"^correction\.env\.ring_radius=900(\.0)?: must exceed correction\.sensing_range"),
    (["correction.env.n_intruders.min=3", "correction.env.n_intruders.max=1"],
     r"^correction\.env\.n_intruders=\{'min': 3, 'max': 1\}: needs 0 <= min <= max"),
], ids=["ring_radius", "n_intruders"])
def test_bad_env_setting_is_refused_naming_the_key_and_the_requirement(override, pattern):
    """A ring inside the sensing range (1000 m) and n_intruders min > max are refused with a
    ConfigError naming the key and what it must satisfy."""
    from dac.core.config import ConfigError

    with pytest.raises(ConfigError, match=pattern):
        EnvParams.from_config(compose(["experiment=correction_smoke"] + override))


def test_live_intruder_count_is_the_episode_target_across_episodes():
    """After every reset and step each environment has exactly its target number of live
    intruders, also in a second episode whose target is smaller than the first's (the slots
    left over from the first episode stay dead)."""
    env = batch([], FixedRow(np.zeros(6)), 40, seed=2)
    for _episode in range(2):
        assert (env.alive.sum(axis=1) == env.target_n).all()
        for _ in range(6):
            env.step(np.full(env.E, COC))
            assert (env.alive.sum(axis=1) == env.target_n).all()
        first_target = env.target_n.copy()
        env.reset()
    assert (env.target_n < first_target).sum() > 5        # the case the guard is about


def test_intruder_goal_lies_goal_offset_counterclockwise_of_its_spawn_point():
    """goal_offset_deg = [80, 100]: each intruder's goal is on the ring, 80-100 deg
    counterclockwise (positive angle) of its spawn point as seen from the ownship."""
    env = batch(["correction.env.goal_offset_deg.min=80", "correction.env.goal_offset_deg.max=100"],
                FixedRow(np.zeros(6)), 30, seed=3)
    e, k = np.nonzero(env.alive)
    start = env.int_xy[e, k] - env.own_xy[e]
    goal = env.int_goal[e, k] - env.own_xy[e]
    np.testing.assert_allclose(np.hypot(goal[:, 0], goal[:, 1]), env.p.ring_radius)
    turn = np.rad2deg(np.arctan2(goal[:, 1], goal[:, 0]) - np.arctan2(start[:, 1], start[:, 0]))
    turn = np.mod(turn, 360.0)
    assert turn.size > 30
    assert np.all((turn >= 80 - 1e-9) & (turn <= 100 + 1e-9)), turn


def test_intruder_at_exactly_the_sensing_range_sees_the_ownship():
    """Sensing is symmetric and inclusive: an intruder exactly sensing_range (1000 m) from
    the ownship is encoded by the ownship (the encoder's `<=`) and, greedy, answers the
    ownship with the argmax of its Q row (WL), not COC."""
    row = np.array([0.0, 0.1, 0.2, 0.9, 0.3, 0.4])        # argmax: WL (3)
    env = batch(["correction.env.intruder_policy=greedy", "correction.env.n_intruders.min=1",
                 "correction.env.n_intruders.max=1"], FixedRow(row), 3)
    env.int_xy = env.own_xy[:, None] + np.array([env.p.sensing_range, 0.0])
    env._observe()
    assert env.present[:, 0].all()
    assert env.intruder_advisories()[:, 0].tolist() == [3, 3, 3]


def test_episode_starts_at_the_origin_dest_range_away_pointing_at_it():
    """At a reset (all environments, then one of them after some steps) the ownship is
    dest_range from its destination with zero heading error."""
    env = batch([], FixedRow(np.zeros(6)), 50, seed=6)
    np.testing.assert_allclose(env.dest_feat[:, 1], env.p.dest_range, atol=1e-6)
    np.testing.assert_allclose(env.dest_feat[:, 0], 0.0, atol=1e-9)
    for _ in range(3):
        env.step(np.zeros(env.E, dtype=np.int64))          # SR: turn off course
    mask = np.arange(env.E) == 7
    env.reset(mask)
    assert env.dest_feat[7, 1] == pytest.approx(env.p.dest_range, abs=1e-6)
    assert abs(env.dest_feat[7, 0]) < 1e-9
    assert abs(env.dest_feat[8, 0]) > 1e-3                 # the others fly on
