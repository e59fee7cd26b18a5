"""Deep correction: training environment, DQN machinery, smoke training, corrected CAS."""

from types import SimpleNamespace

import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env

from dac.config import ConfigError, compose
from dac.correction.dqn import gradient_step, make_networks, td_loss
from dac.correction.env import EnvParams, TrafficBatch, make_env
from dac.correction.network import CorrectionNet, load_network, save_network
from dac.correction.policy import CorrectedCAS, corrected_cas, load_or_train, network_path
from dac.correction.replay import PrioritizedReplayBuffer, ReplayBuffer
from dac.encoding import Encoder
from dac.geometry import relative_state
from dac.mdp import COC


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
    from dac import cas as cas_registry

    cfg = compose(["experiment=correction_smoke", "cas=corrected_closest", "cas.w_c=0.05",
                   f"paths.outputs={small_outputs}"])
    assert cfg.correction.encoding == "closest"
    load_or_train(smoke_cfg, small_table, progress=False)       # the smoke net, cached
    cas = corrected_cas(cfg)
    assert cas.name == "corrected_closest" and cas.w_c == 0.05
    if "corrected_closest" in cas_registry.CAS_FACTORIES:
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
