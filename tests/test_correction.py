"""Deep correction: training environment, DQN machinery, smoke training, corrected CAS."""

from types import SimpleNamespace

import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env

from dac.cas.encoding import Encoder
from dac.core.config import ConfigError, compose
from dac.core.geometry import relative_state
from dac.correction.dqn import gradient_step, make_networks, td_loss
from dac.correction.env import EnvParams, TrafficBatch, make_env
from dac.correction.network import CorrectionNet, load_network, save_network
from dac.correction.policy import CorrectedCAS, corrected_cas, load_or_train, network_path
from dac.correction.replay import PrioritizedReplayBuffer, ReplayBuffer
from dac.table.mdp import COC


@pytest.fixture(scope="module")
def smoke_cfg(small_outputs):
    return compose(["experiment=correction_smoke", f"paths.outputs={small_outputs}"])


def test_check_env_passes(smoke_cfg, small_table):
    env = make_env(smoke_cfg, small_table)
    check_env(env, skip_render_check=True)


def test_seeded_resets_reproduce(smoke_cfg, small_table):
    def rollout(seed):
        env = make_env(smoke_cfg, small_table)
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for a in [5, 0, 4, 2, 5, 5, 1, 3] * 5:
            obs, r, term, trunc, info = env.step(a)
            out.append(np.append(obs, r))
        return np.concatenate(out)

    np.testing.assert_array_equal(rollout(7), rollout(7))
    assert not np.array_equal(rollout(7), rollout(8))


def test_batch_env_physics(smoke_cfg, small_table):
    params = EnvParams.from_config(smoke_cfg)
    env = TrafficBatch(params, small_table, 8, np.random.default_rng(0))
    env.reset()
    np.testing.assert_allclose(np.hypot(*env.dest.T), params.dest_range)
    # intruders start on the ring, within the per-episode target count
    d = np.hypot(*(env.int_xy - env.own_xy[:, None]).transpose(2, 0, 1))
    np.testing.assert_allclose(d[env.alive], params.ring_radius)
    assert np.all(env.alive.sum(1) == env.target_n)
    xy0 = env.own_xy.copy()
    reward, term, trunc, info = env.step(np.full(8, COC))
    np.testing.assert_allclose(np.hypot(*(env.own_xy - xy0).T), params.own_speed * params.dt)
    # flying straight at the destination: the digression term dominates, reward > 0
    assert np.all(reward > 0) and not term.any() and not trunc.any()


def test_network_roundtrip(tmp_path):
    net = CorrectionNet(hidden=(16, 8), dueling=True)
    save_network(net, tmp_path / "n.pt", {"complete": True})
    back, extra = load_network(tmp_path / "n.pt")
    x = torch.rand(5, 23)
    torch.testing.assert_close(net(x), back(x))
    assert extra["complete"]


@pytest.mark.parametrize("prioritized", [False, True])
def test_td_loss_on_fixed_batch_goes_down(smoke_cfg, small_table, prioritized):
    torch.manual_seed(0)
    torch.set_num_threads(1)       # a tiny net: more threads only contend
    rng = np.random.default_rng(0)
    params = EnvParams.from_config(smoke_cfg)
    env = TrafficBatch(params, small_table, 8, rng)
    buf = (PrioritizedReplayBuffer(4000, rng) if prioritized else ReplayBuffer(4000, rng))
    env.reset()
    for _ in range(250):
        obs, q_lo = env.obs, env.q_lo
        a = rng.integers(0, 6, 8)
        r, term, trunc, _ = env.step(a)
        buf.add(obs, q_lo, a, r, env.obs, env.q_lo, term)
        if (term | trunc).any():
            env.reset(term | trunc)
    dqn = smoke_cfg.correction.dqn
    q_net, target, opt = make_networks(dqn, "cpu")
    fixed = buf.sample(256)
    fixed["weight"] = torch.ones(256)
    before = td_loss(fixed, q_net, target, 0.25, 0.95, True, 1.0)[0].item()
    for _ in range(300):
        batch = buf.sample(64)
        _, _, td = gradient_step(batch, q_net, target, opt, 0.25, 0.95, True, 1.0, 10.0)
        buf.update_priorities(batch["index"], td)
    after = td_loss(fixed, q_net, target, 0.25, 0.95, True, 1.0)[0].item()
    assert after < 0.5 * before


def test_smoke_training_end_to_end(smoke_cfg, small_table):
    import pandas as pd

    net, path, cached = load_or_train(smoke_cfg, small_table, progress=False)
    assert path == network_path(smoke_cfg) and path.exists()
    log = pd.read_csv(path.with_suffix(".log.csv"))
    assert log["step"].iloc[-1] >= smoke_cfg.correction.dqn.total_steps
    assert log["updates"].iloc[-1] > 0 and np.isfinite(log["td_loss"].dropna()).all()
    assert {"episode_return", "nmac_per_episode", "epsilon", "steps_per_s"} <= set(log)
    # the artifact round-trips and a second request is served from the cache
    again, _, cached = load_or_train(smoke_cfg, small_table, progress=False)
    assert cached
    x = torch.rand(4, 23)
    torch.testing.assert_close(net(x), again(x))


def _obs_for(states, own, n, heading):
    """A minimal Observations stand-in: pairs sorted by ownship, plus per-aircraft fields."""
    xy = np.zeros((n, 2))
    dest = np.column_stack([np.full(n, 5000.0), np.zeros(n)])
    return SimpleNamespace(states=states, own=own, n=n, xy=xy, heading=heading, dest=dest,
                           prev_dist=np.full(n, 5000.0))


@pytest.mark.parametrize("encoding", ["sector", "closest"])
def test_zero_weight_is_vicas_multi(small_table, encoding):
    """With w_c = 0 the corrected CAS issues exactly max-min VICAS's advisories."""
    rng = np.random.default_rng(1)
    n = 300
    states, own = [], []
    for i in range(n):
        k = rng.integers(0, 5)   # 0..4 intruders, at most one per quadrant
        quads = rng.choice(4, size=k, replace=False)
        theta = (quads + rng.uniform(0.02, 0.98, k)) * np.pi / 2
        s = np.column_stack([rng.uniform(100, 1000, k), theta, rng.uniform(0, 2 * np.pi, k),
                             np.full(k, 50.0), np.full(k, 50.0)])
        states.append(s)
        own.append(np.full(k, i))
    states, own = np.concatenate(states), np.concatenate(own)
    obs = _obs_for(states, own, n, rng.uniform(0, 2 * np.pi, n))
    net = CorrectionNet()
    cas = CorrectedCAS("c", small_table, Encoder(encoding, 1000.0), net, w_c=0.0)
    adv = cas.advise(obs)
    q = small_table.q_values(states)
    expected = np.full(n, COC)
    for i in range(n):
        rows = q[own == i]
        if rows.shape[0]:
            expected[i] = np.argmax(rows.min(axis=0))
    np.testing.assert_array_equal(adv, expected)
    # a non-zero weight does change some advisories (the network is used at all)
    cas.w_c = 0.9
    assert np.any(cas.advise(obs) != expected)


def test_corrected_cas_factory(small_outputs, smoke_cfg, small_table):
    from dac.cas import base as cas_registry

    cfg = compose(["experiment=correction_smoke", "cas=corrected_closest", "cas.w_c=0.05",
                   f"paths.outputs={small_outputs}"])
    assert cfg.correction.encoding == "closest"
    load_or_train(smoke_cfg, small_table, progress=False)       # the smoke net, cached
    cas = corrected_cas(cfg)
    assert cas.name == "corrected_closest" and cas.w_c == 0.05
    assert cas_registry.make_cas(cfg).name == "corrected_closest"
    states = relative_state(np.zeros((1, 2)), [0.0], [50.0], [[400.0, 0.0]], [np.pi], [50.0])
    adv = cas.advise(_obs_for(states, np.zeros(1, int), 2, np.zeros(2)))
    assert adv.shape == (2,) and adv[1] == COC
    bad = compose(["experiment=correction_smoke", "cas=corrected_sector", "correction=closest",
                   f"paths.outputs={small_outputs}"])
    with pytest.raises(ConfigError, match="correction"):
        corrected_cas(bad)
    missing = compose(["experiment=correction_smoke", "cas=corrected_sector",
                       "cas.train_if_missing=false", f"paths.outputs={small_outputs}"])
    with pytest.raises(ConfigError, match="python -m dac.train"):
        corrected_cas(missing)


# -- the correction reward on hand-placed intruders -------------------------------------------

def _placed(params, table, intruders, heading_deg=30.0, dest=(5000.0, 0.0), prev=5010.0):
    """A one-environment batch with the ownship at the origin heading `heading_deg`, its
    destination `dest` (m) and previous distance `prev`, and intruders at `intruders` (x, y)."""
    env = TrafficBatch(params, table, 1, np.random.default_rng(0))
    env.reset()
    env.own_xy[:] = 0.0
    env.own_h[:] = np.deg2rad(heading_deg)
    env.dest[:] = dest
    env.prev_dist[:] = prev
    env.alive[:] = False
    for k, xy in enumerate(intruders):
        env.int_xy[0, k] = xy
        env.int_h[0, k] = np.pi
        env.int_v[0, k] = 50.0
        env.alive[0, k] = True
    env._observe()
    return env


NORM = 50 + 3 * 10**2 + 7000 + np.e * 500      # the MDP's normaliser (w_a = 3 there)


def test_correction_reward_hand_worked(smoke_cfg, small_table):
    """Reward after a strong left with intruders at 100 m and 600 m, heading 30 deg off the
    destination, 10 m closer than before, every term worked out by hand (SPEC 3)."""
    params = EnvParams.from_config(smoke_cfg)
    env = _placed(params, small_table, [(0.0, 100.0), (600.0, 0.0)])
    r, arrived = env._reward(np.array([4]))                     # SL, 10 deg/s
    manoeuvre = 50 + 2 * 10**2                                  # correction's w_a = 2
    closeness = (7000 + 500 * np.exp(50 / 150) + 500 * np.exp(-450 / 150)) / 4
    deviation = 0.8 * 30
    progress = -50 * (5000 - 5010)
    assert r[0] == pytest.approx((-manoeuvre - closeness - deviation + progress) / NORM,
                                 rel=1e-9)
    assert not arrived[0]
    # clear of intruders, MAINTAIN: only the conflict term, the deviation and the progress
    env = _placed(params, small_table, [])
    assert env._reward(np.array([2]))[0][0] == pytest.approx((-50 - 24 + 500) / NORM, rel=1e-9)


def test_correction_reward_nmac_step_and_slots(smoke_cfg, small_table):
    """The NMAC term is paid at 149 m, not at 151 m; with five intruders the closest
    encoding counts the four nearest (the 900 m one adds nothing)."""
    params = EnvParams.from_config(smoke_cfg)
    env = _placed(params, small_table, [(149.0, 0.0), (0.0, -151.0)], heading_deg=0.0,
                  prev=5000.0)
    r = env._reward(np.array([COC]))[0][0]
    close = (7000 + 500 * np.exp(1 / 150) + 500 * np.exp(-1 / 150)) / 4
    assert r == pytest.approx(-close / NORM, rel=1e-9)
    ranges = [200.0, 300.0, 400.0, 500.0, 900.0]
    env = _placed(params, small_table, [(x, 0.0) for x in ranges], heading_deg=0.0,
                  prev=5000.0)
    close = sum(500 * np.exp(-(x - 150) / 150) for x in ranges[:4]) / 4
    assert env._reward(np.array([COC]))[0][0] == pytest.approx(-close / NORM, rel=1e-9)


def test_arrival_reward_and_flag(smoke_cfg, small_table):
    from dataclasses import replace

    params = replace(EnvParams.from_config(smoke_cfg), w_dest=100.0)
    env = _placed(params, small_table, [], heading_deg=0.0, dest=(100.0, 0.0), prev=150.0)
    r, arrived = env._reward(np.array([COC]))
    assert arrived[0]
    assert r[0] == pytest.approx((-50 * (100 - 150) + 100) / NORM, rel=1e-9)


def test_env_flies_the_simulator_kinematics(smoke_cfg, small_table):
    """One env step turns and moves the ownship and the intruders exactly as the simulator's
    Kinematics does (greedy intruders, so their advisories can be read before the step)."""
    from dataclasses import replace

    from dac.sim.traffic import Kinematics

    params = replace(EnvParams.from_config(smoke_cfg), softmax=False)
    kin = Kinematics.from_config(smoke_cfg)
    env = TrafficBatch(params, small_table, 6, np.random.default_rng(3))
    env.reset()
    for a in [COC, 0, 1, 2, 3, 4, COC, COC]:
        actions = np.full(6, a)
        own_xy, own_h, dest = env.own_xy.copy(), env.own_h.copy(), env.dest.copy()
        alive = env.alive.copy()
        xy, h, v, goal = (env.int_xy[alive], env.int_h[alive], env.int_v[alive],
                          env.int_goal[alive])
        adv = env.intruder_advisories()[alive]
        env.step(actions)
        new_h = kin.new_headings(own_xy, own_h, dest, actions)
        np.testing.assert_allclose(env.own_h, new_h)
        np.testing.assert_allclose(env.own_xy, kin.move(own_xy, new_h, np.full(6, 50.0)))
        hi = kin.new_headings(xy, h, goal, adv)
        xi = kin.move(xy, hi, v)
        # intruders that left this step were replaced elsewhere: compare the ones that stay
        e = np.nonzero(alive)[0]
        stays = ((np.hypot(*(xi - env.own_xy[e]).T) <= params.ring_radius)
                 & (np.hypot(*(goal - xi).T) >= params.intruder_arrival_radius))
        assert stays.sum() > 0
        np.testing.assert_allclose(env.int_h[alive][stays], hi[stays])
        np.testing.assert_allclose(env.int_xy[alive][stays], xi[stays])


# -- the TD target and a learning run with a known answer ------------------------------------

class _Lookup(torch.nn.Module):
    """A 'network' whose output row is chosen by obs[:, 0] (a state id): exact values."""

    def __init__(self, rows):
        super().__init__()
        self.rows = torch.tensor(rows, dtype=torch.float32)

    def forward(self, obs):
        return self.rows[obs[:, 0].long()]


def _two_transitions():
    obs = torch.zeros(2, 23)
    obs[:, 0] = torch.tensor([0.0, 1.0])
    next_obs = torch.zeros(2, 23)
    next_obs[:, 0] = torch.tensor([2.0, 3.0])
    return {
        "obs": obs, "next_obs": next_obs,
        "q_lo": torch.tensor([[-0.2, -0.2, -0.6, -0.2, -0.2, -0.2],
                              [0.0, 0.0, 0.0, 0.0, 0.0, -0.1]]),
        "next_q_lo": torch.tensor([[-0.1, -0.3, -0.2, -0.4, -0.5, -0.05],
                                   [-0.1, -0.1, -0.1, -0.1, -0.1, -0.1]]),
        "action": torch.tensor([2, 5]), "reward": torch.tensor([0.5, -0.25]),
        "terminated": torch.tensor([0.0, 1.0]), "weight": torch.ones(2),
    }


ONLINE = [[0, 0, 0.4, 0, 0, 0], [0, 0, 0, 0, 0, 0.2], [0, 1.6, 0, 0, 0, 0], [1, 0, 0, 0, 0, 0]]
TARGET = [[0] * 6, [0] * 6, [0, 0.2, 0, 0, 0, 0.8], [0.5, 0, 0, 0, 0, 0]]


@pytest.mark.parametrize("double_q", [True, False])
def test_td_target_by_hand(double_q):
    """y = r + gamma (1 - terminated) Qc(s', a*; target), Qc = 0.75 Q_lo(s') + 0.25 delta(s'),
    on two transitions, the second terminal, worked out by hand (w_c = 0.25, gamma = 0.95).

    Transition 0: the online Qc(s') = [-0.075, 0.175, -0.15, -0.3, -0.375, -0.0375] picks
    a* = 1 (double Q), where the target's Qc(s') = [-0.075, -0.175, -0.15, -0.3, -0.375,
    0.1625] is -0.175 (its own argmax, a = 5, gives 0.1625). Q(s, a=2) = 0.75 (-0.6) + 0.25
    (0.4) = -0.35. Transition 1 is terminal: y = r = -0.25; Q(s, 5) = -0.075 + 0.05."""
    batch = _two_transitions()
    loss, td, q_sa = td_loss(batch, _Lookup(ONLINE), _Lookup(TARGET), 0.25, 0.95, double_q,
                             1.0)
    bootstrap = -0.175 if double_q else 0.1625
    y = np.array([0.5 + 0.95 * bootstrap, -0.25])
    q = np.array([-0.35, -0.025])
    np.testing.assert_allclose(q_sa.numpy(), q, atol=1e-6)
    np.testing.assert_allclose(td.numpy(), y - q, atol=1e-6)
    e = np.abs(y - q)
    huber = np.where(e < 1.0, 0.5 * e**2, e - 0.5)    # delta = 1 (non-double: |td| > 1)
    assert loss.item() == pytest.approx(huber.mean(), abs=1e-6)


def test_learning_reaches_the_known_values():
    """A tiny network learns a two-step chain by the DQN update with the correction: every
    action of s0 leads to s1, every action of s1 ends the episode; the corrected values reach
    Q*(s1, a) = R1(a) and Q*(s0, a) = R0(a) + 0.95 max R1 within 0.02. Q_lo differs between
    s0, s1 and the terminal successor, so a target that takes Q_lo from the wrong state, or
    bootstraps through the terminal, converges elsewhere."""
    from omegaconf import OmegaConf

    torch.manual_seed(0)
    torch.set_num_threads(1)       # a tiny net: more threads only contend
    rng = np.random.default_rng(0)
    r0 = np.array([0.0, 0.05, -0.1, 0.0, 0.0, -0.05])
    r1 = np.array([-0.2, -0.1, 0.0, -0.1, -0.2, 0.1])
    q_lo = {0: np.zeros(6), 1: -np.ones(6), 2: np.full(6, 2.0)}
    obs = {s: np.eye(23, dtype=np.float32)[s] for s in (0, 1, 2)}
    buf = ReplayBuffer(64, rng)
    for a in range(6):
        buf.add(obs[0][None], q_lo[0][None], [a], [r0[a]], obs[1][None], q_lo[1][None], [0.0])
        buf.add(obs[1][None], q_lo[1][None], [a], [r1[a]], obs[2][None], q_lo[2][None], [1.0])
    dqn = OmegaConf.create({"hidden": [16], "dueling": True, "lr": 3e-3, "adam_eps": 1e-8})
    q_net, target, opt = make_networks(dqn, "cpu")
    for i in range(1500):
        gradient_step(buf.sample(32), q_net, target, opt, 0.25, 0.95, True, 1.0, 10.0)
        if i % 50 == 49:
            target.load_state_dict(q_net.state_dict())
    x = torch.from_numpy(np.stack([obs[0], obs[1]]))
    lo = torch.tensor(np.stack([q_lo[0], q_lo[1]]), dtype=torch.float32)
    from dac.correction.network import corrected_q

    with torch.no_grad():
        q = corrected_q(q_net, x, lo, 0.25).numpy()
    np.testing.assert_allclose(q[1], r1, atol=0.02)
    np.testing.assert_allclose(q[0], r0 + 0.95 * r1.max(), atol=0.02)


# -- resuming an interrupted training ---------------------------------------------------------

class _Interrupt(Exception):
    pass


def test_interrupted_training_resumes(tmp_path, small_table):
    """A smoke training stopped at step 1300 resumes from its step-1000 checkpoint, finishes
    the same 2000 steps with a valid artifact and a log without repeated rows, and ends with
    the same weights as an uninterrupted run (the checkpoint holds the whole state)."""
    import pandas as pd

    over = ["experiment=correction_smoke", "correction.dqn.total_steps=2000",
            "correction.dqn.checkpoint_every=500"]
    cfg = compose(over + [f"paths.outputs={tmp_path / 'a'}"])

    def stop(step):
        if step >= 1300:
            raise _Interrupt

    with pytest.raises(_Interrupt):
        load_or_train(cfg, small_table, progress=False, on_step=stop)
    path = network_path(cfg)
    assert not path.exists() and path.with_suffix(".partial.pt").exists()
    net, path, cached = load_or_train(cfg, small_table, progress=False)
    assert not cached
    _, extra = load_network(path)
    assert extra["complete"] and extra["steps"] == 2000 and extra["resumed_from"] == 1000
    assert not path.with_suffix(".partial.pt").exists()
    log = pd.read_csv(path.with_suffix(".log.csv"))
    assert log["step"].is_monotonic_increasing and log["step"].is_unique
    assert log["step"].iloc[-1] == 2000
    # the uninterrupted run
    ref = compose(over + [f"paths.outputs={tmp_path / 'b'}"])
    ref_net, _, _ = load_or_train(ref, small_table, progress=False)
    for p, q in zip(net.parameters(), ref_net.parameters(), strict=True):
        torch.testing.assert_close(p, q, rtol=0, atol=0)
    ref_log = pd.read_csv(network_path(ref).with_suffix(".log.csv"))
    cols = ["step", "updates", "episodes", "episode_return", "td_loss"]
    pd.testing.assert_frame_equal(log[cols], ref_log[cols])


def test_resume_ignores_the_solver_thread_count(tmp_path, small_table):
    """The thread count of the table's solver changes no network (it is not in the network
    key), so a training interrupted under one count resumes under another from its last
    checkpoint instead of starting again from step 0."""
    over = ["experiment=correction_smoke", "correction.dqn.total_steps=600",
            "correction.dqn.checkpoint_every=200", f"paths.outputs={tmp_path}"]
    cfg = compose(over + ["mdp.solver.threads=1"])

    def stop(step):
        if step >= 450:
            raise _Interrupt

    with pytest.raises(_Interrupt):
        load_or_train(cfg, small_table, progress=False, on_step=stop)
    again = compose(over + ["mdp.solver.threads=2"])
    assert network_path(again) == network_path(cfg)
    _, path, _ = load_or_train(again, small_table, progress=False)
    _, extra = load_network(path)
    assert extra["complete"] and extra["steps"] == 600 and extra["resumed_from"] == 400


# -- Q_lo over every sensed intruder ----------------------------------------------------------

@pytest.mark.parametrize("encoding", ["sector", "closest"])
def test_q_lo_all_at_zero_weight_is_vicas_multi(small_table, encoding):
    """With cas.q_lo = all and w_c = 0 the corrected CAS issues VICASMulti's advisories,
    with many random intruders per aircraft (some beyond the sensing range); with the
    authors' slots (4 intruders) some advisories differ."""
    from dac.cas.base import TableCAS
    from dac.sim.traffic import observe, sense_pairs

    rng = np.random.default_rng(5)
    n = 400
    xy = rng.uniform(0, 4000, (n, 2))
    heading = rng.uniform(0, 2 * np.pi, n)
    speed = np.full(n, 50.0)
    dest = rng.uniform(0, 4000, (n, 2))
    obs = observe(xy, heading, speed, dest, sense_pairs(xy, 1200.0), sensing_range=1200.0)
    assert obs.counts.max() > 6
    cas = CorrectedCAS("c", small_table, Encoder(encoding, 1000.0), CorrectionNet(), w_c=0.0,
                       q_lo="all")
    np.testing.assert_array_equal(cas.advise(obs), _vicas_within(obs, small_table, 1000.0))
    # the sensing ranges agree in the simulator (1000 m): exactly VICASMulti
    obs = observe(xy, heading, speed, dest, sense_pairs(xy, 1000.0), sensing_range=1000.0)
    vicas = TableCAS("vicas_multi", small_table, "min").advise(obs)
    np.testing.assert_array_equal(cas.advise(obs), vicas)
    slots = CorrectedCAS("c", small_table, Encoder(encoding, 1000.0), CorrectionNet(),
                         w_c=0.0, q_lo="slots")
    assert np.any(slots.advise(obs) != vicas)
    with pytest.raises(ConfigError, match="cas.q_lo"):
        CorrectedCAS("c", small_table, Encoder(encoding, 1000.0), CorrectionNet(), w_c=0.0,
                     q_lo="every")


def _vicas_within(obs, table, sensing_range):
    """Brute-force max-min VICAS over the intruders within `sensing_range` (COC if none)."""
    q = table.q_values(obs.states)
    adv = np.full(obs.n, COC)
    for i in range(obs.n):
        rows = q[(obs.own == i) & (obs.states[:, 0] <= sensing_range)]
        if rows.shape[0]:
            adv[i] = np.argmax(rows.min(axis=0))
    return adv


@pytest.mark.parametrize("experiment", ["null", "smoke", "paper", "correction_smoke"])
@pytest.mark.parametrize("sim", ["airspace", "stress", "alerts", "slices", "trajectories"])
def test_correction_config_resolves_everywhere(experiment, sim):
    """The correction's interpolations of the simulator's and the MDP's numbers resolve in
    every experiment and sim, and equal what they stand for."""
    from omegaconf import OmegaConf

    from dac.sim.traffic import Kinematics

    for cas in ("corrected_sector", "corrected_closest"):
        exp = [] if experiment == "null" else [f"experiment={experiment}"]
        cfg = compose([*exp, f"sim={sim}", f"cas={cas}"])
        OmegaConf.resolve(cfg)
        c, m = cfg.correction, cfg.mdp.reward
        assert c.encoding == cfg.cas.encoding
        assert c.sensing_range == cfg.sim.sensing_range
        assert c.env.own_speed == c.env.intruder_speed.min == cfg.sim.speed
        assert (c.reward.w_nmac, c.reward.w_rho, c.reward.rho_nmac) == (m.w_nmac, m.w_rho,
                                                                        m.rho_nmac)
        kin, ref = EnvParams.from_config(cfg).kinematics, Kinematics.from_config(cfg)
        assert (kin.dt, kin.max_turn, kin.snap) == (ref.dt, ref.max_turn, ref.snap)
        np.testing.assert_array_equal(kin.turn_rates, ref.turn_rates)
