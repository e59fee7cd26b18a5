"""Training the correction in the airspace (dac.correction.airspace_env, correction.env=airspace):
a three-aircraft step worked by hand, the warm-up's density, and the DQN loop over it
(deterministic for a seed, resumable step for step)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from dac.core.config import compose
from dac.correction.airspace_env import AirspaceBatch
from dac.correction.policy import load_or_train, network_key, network_path
from dac.sim.airspace import Airspace, Traffic, expected_airborne
from dac.table.mdp import COC

MAINTAIN = 2
AIR = ["experiment=correction_smoke", "correction/env=airspace"]


@pytest.fixture(scope="module")
def air_cfg(small_outputs):
    return compose([*AIR, f"paths.outputs={small_outputs}"])


def _hand_airspace(cfg, s: float) -> Airspace:
    """A, B head-on 600 m apart on the x axis; C, 900 m north of B, one step (s m) short of
    its arrival circle; D takes off at step 1 far from everyone."""
    traffic = Traffic(
        takeoff_step=np.array([0, 0, 0, 1]),
        origin=np.array([[0.0, 0.0], [600.0, 0.0], [600.0, 900.0], [9000.0, 9000.0]]),
        dest=np.array([[5000.0, 0.0], [-5000.0, 0.0], [600.0 + 100.0 + s, 900.0],
                       [9500.0, 9000.0]]),
        heading=np.array([0.0, np.pi, 0.0, 0.0]))
    return Airspace(cfg, cas=None, traffic=traffic)


def test_a_three_aircraft_step_worked_by_hand(air_cfg, small_table):
    """Each aircraft's transition: its state, the next state it sees after everyone moved
    (the arrived flight C seen by nobody, but itself still seeing B), its reward from the
    ring's terms, terminal only for C; then C is gone and D has taken off."""
    env = AirspaceBatch(air_cfg, small_table, np.random.default_rng(0))
    s = float(air_cfg.sim.speed) * float(air_cfg.sim.dt)          # m flown in one step
    assert s == 50.0
    env.start(_hand_airspace(air_cfg, s))
    scale = np.array([1000.0, 2 * np.pi, 2 * np.pi, 50.0, 50.0])
    # before the step: A sees B 600 m dead ahead, flying the opposite way; B sees A the same
    # way, then C 900 m to its right (B faces west, C is north: 270 deg counter-clockwise);
    # C (facing east) sees B 900 m to its right (south: 270 deg)
    np.testing.assert_allclose(env.obs[0, :5], np.array([600, 0, np.pi, 50, 50]) / scale)
    np.testing.assert_allclose(env.obs[1, :5], np.array([600, 0, np.pi, 50, 50]) / scale)
    np.testing.assert_allclose(env.obs[1, 5:10], np.array([900, 1.5 * np.pi, np.pi, 50, 50])
                               / scale, atol=1e-12)
    np.testing.assert_allclose(env.obs[2, :5], np.array([900, 1.5 * np.pi, np.pi, 50, 50])
                               / scale, atol=1e-12)
    actions = np.array([MAINTAIN, MAINTAIN, COC])
    reward, terminated, truncated, info = env.step(actions)

    # next states, by hand: A at (50, 0), B at (550, 0), C at (650, 900) (arrived)
    ab = 600.0 - 2 * s
    bc = np.hypot(2 * s, 900.0)
    c_to_b = np.mod(np.arctan2(-900.0, -2 * s), 2 * np.pi)        # C heads east (0)
    want_slots = {0: [ab, 0.0, np.pi, 50, 50], 1: [ab, 0.0, np.pi, 50, 50],
                  2: [bc, c_to_b, np.pi, 50, 50]}
    for row, slot in want_slots.items():
        np.testing.assert_allclose(env.next_obs[row, :5], np.array(slot) / scale, atol=1e-12)
        # B no longer sees C (arrived) although it is 905 m away; nobody has a second slot
        assert not env.next_obs[row, 5:20].any(), row
    # destination features: heading error / pi, distance and previous distance / 10 km
    dest = {0: (5000.0 - s, 5000.0), 1: (5600.0 - s, 5600.0), 2: (100.0, 100.0 + s)}
    for row, (dist, prev) in dest.items():
        np.testing.assert_allclose(env.next_obs[row, 20:], [0.0, dist / 1e4, prev / 1e4],
                                   atol=1e-7)
    np.testing.assert_array_equal(terminated, [False, False, True])
    np.testing.assert_array_equal(truncated, [False, False, False])
    # reward: - manoeuvre penalty - closeness of the slots / 4 + w_digression x progress
    p, m = env.p, env.p.reward_model
    close = {0: m.closeness(np.array([ab]))[0], 1: m.closeness(np.array([ab]))[0],
             2: m.closeness(np.array([bc]))[0]}
    for row, a in enumerate(actions):
        want = (-m.action_penalty()[a] - close[row] / 4 + p.w_digression * s) / p.normaliser
        assert reward[row] == pytest.approx(want, rel=1e-12), row
    # the next states' Q_lo is the table's row of each one's slot
    np.testing.assert_allclose(env.next_q_lo[0], small_table.q_values(
        np.array([want_slots[0]]))[0])
    # afterwards: A, B and the new D (index 3) are airborne; D senses nobody
    np.testing.assert_array_equal(env.air.ids, [0, 1, 3])
    assert env.obs.shape[0] == 3 and not env.obs[2, :20].any()
    np.testing.assert_allclose(env.obs[:2], env.next_obs[:2])
    assert info["episode"]["arrived"].tolist() == [True]       # C's flight ended


def test_the_warm_up_brings_the_density_of_the_rate(small_outputs, small_table):
    """After the warm-up the airspace holds at least about the rate's steady airborne count
    of straight flights (expected_airborne; avoidance only lengthens flights), not the 100
    flights it starts with; without a warm-up it holds those."""
    over = [*AIR, f"paths.outputs={small_outputs}", "correction.env.rate.min=60",
            "correction.env.rate.max=60", "rate=60"]
    cfg = compose(over)
    want = expected_airborne(cfg)
    cold = AirspaceBatch(compose([*over, "correction.env.warmup_s=0"]), small_table,
                         np.random.default_rng(1))
    cold.reset()
    assert cold.obs.shape[0] < 0.5 * want
    env = AirspaceBatch(cfg, small_table, np.random.default_rng(1))
    env.reset()
    assert want > 200 and env.rate == 60.0
    assert 0.85 * want < env.obs.shape[0] < 2 * want, (env.obs.shape[0], want)
    # the window then runs its steps, its last one truncating every flight
    for _ in range(env.window_steps):
        n = env.obs.shape[0]
        _, terminated, truncated, info = env.step(np.full(n, COC))
    assert truncated.all() != terminated.any() and info["window_end"]
    env.reset(info["_episode"])
    assert env.episode == 2 and env.window_t == 0


def test_a_flight_arrival_alone_starts_no_new_episode(air_cfg, small_table):
    env = AirspaceBatch(air_cfg, small_table, np.random.default_rng(0))
    env.start(_hand_airspace(air_cfg, 50.0))
    _, terminated, _, info = env.step(np.array([MAINTAIN, MAINTAIN, COC]))
    assert terminated.any() and not info["window_end"]
    env.reset(info["_episode"])
    assert env.episode == 1 and env.air.ids.tolist() == [0, 1, 3]


def test_the_network_key_names_the_environment(air_cfg, small_outputs):
    ring = compose(["experiment=correction_smoke", f"paths.outputs={small_outputs}"])
    assert "kind" not in network_key(ring)["correction"]["env"]      # keyed as before
    assert network_key(air_cfg)["correction"]["env"]["kind"] == "airspace"
    assert network_path(air_cfg) != network_path(ring)


def test_the_build_hint_of_an_airspace_network_names_its_environment():
    """A missing airspace-trained network's hint (`train_command`) is a command that builds
    exactly that network (its key), naming `correction/env=airspace`; the ring's names none."""
    from dac.correction.policy import train_command

    for cas, env in (("corrected_closest_airspace", "airspace"), ("corrected_closest", None)):
        cfg = compose([f"cas={cas}"])
        command = train_command(cfg)
        assert command.startswith("python -m dac.train ") and "plus the overrides" not in command
        over = command.split()[3:]
        assert ("correction/env=airspace" in over) == (env == "airspace")
        assert network_key(compose(over)) == network_key(cfg)


class _Interrupt(Exception):
    pass


def test_airspace_training_is_deterministic_and_resumes_step_for_step(tmp_path, small_table):
    """The DQN loop over the airspace: one network acts for every airborne aircraft (the
    transitions are aircraft-steps), two runs of one seed give the same weights, and a run
    interrupted after its first checkpoint resumes to those same weights."""
    over = [*AIR, "correction.env.warmup_s=5", "correction.env.window_s=10",
            "correction.dqn.total_steps=2500", "correction.dqn.learning_starts=300",
            "correction.dqn.batch_size=64", "correction.dqn.train_freq=16",
            "correction.dqn.checkpoint_every=1000"]
    cfg_a = compose(over + [f"paths.outputs={tmp_path / 'a'}"])

    def stop(step):
        if step >= 1500:
            raise _Interrupt

    with pytest.raises(_Interrupt):
        load_or_train(cfg_a, small_table, progress=False, on_step=stop)
    net_a, path, _ = load_or_train(cfg_a, small_table, progress=False)
    import pandas as pd

    log = pd.read_csv(path.with_suffix(".log.csv"))
    assert log["step"].is_unique and log["step"].iloc[-1] >= 2500
    # a window of 10 steps at 100+ airborne: every iteration adds one transition per aircraft
    assert log["episodes"].sum() > 100
    ref = compose(over + [f"paths.outputs={tmp_path / 'b'}"])
    net_b, _, _ = load_or_train(ref, small_table, progress=False)
    for p, q in zip(net_a.parameters(), net_b.parameters(), strict=True):
        torch.testing.assert_close(p, q, rtol=0, atol=0)


def test_the_attention_encoder_trains_in_the_airspace(tmp_path, small_table):
    """The encoder over all sensed intruders in the airspace environment: its wider input
    (max_intruders slots and flags) goes through the batch, the replay and the network."""
    from dac.correction.network import load_network

    cfg = compose(["experiment=correction_smoke", "correction=attention",
                   "correction/env=airspace", "correction.env.warmup_s=5",
                   "correction.env.window_s=5", "correction.dqn.total_steps=800",
                   "correction.dqn.learning_starts=200", "correction.dqn.batch_size=32",
                   "correction.dqn.train_freq=32", f"paths.outputs={tmp_path}"])
    env = AirspaceBatch(cfg, small_table, np.random.default_rng(0))
    env.reset()
    k = int(cfg.correction.max_intruders)
    assert env.obs.shape[1] == 6 * k + 3 and env.slots.shape[1] == k
    net, path, _ = load_or_train(cfg, small_table, progress=False)
    loaded, _ = load_network(path)
    x = torch.as_tensor(env.obs[:5])
    torch.testing.assert_close(net(x), loaded(x))
