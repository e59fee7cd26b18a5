"""Guards of the DQN loop and the replay buffer: each test fails on one change to the source
that would move trained networks while the other tests stay green (docs/reference/testing.md)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy import stats

import dac.correction.dqn as dqn_mod
from dac.cas.encoding import OBS_DIM
from dac.core.config import compose
from dac.correction.env import TrafficBatch
from dac.correction.replay import PrioritizedReplayBuffer, ReplayBuffer
from dac.table.mdp import N_ACTIONS


class FlatTable:
    """A stand-in Q table: every state has the same Q row (fast, and no solve needed)."""

    def __init__(self, row=(0.0, -0.1, -0.2, -0.1, 0.0, 0.05)):
        self.q_terminal = np.asarray(row, dtype=float)

    def q_values(self, states):
        return np.tile(self.q_terminal, (np.asarray(states).reshape(-1, 5).shape[0], 1))


# a short loop: 4 envs x 150 iterations, learning from step 100, a target copy every 48 steps
LOOP = ["experiment=correction_smoke", "correction.env.n_envs=4", "correction.env.max_steps=7",
        "correction.dqn.total_steps=600", "correction.dqn.learning_starts=100",
        "correction.dqn.batch_size=16", "correction.dqn.train_freq=4",
        "correction.dqn.target_update=48", "correction.dqn.log_every=4",
        "correction.dqn.hidden=[8]", "correction.dqn.discount=0.77",
        "correction.dqn.eps_start=0.9", "correction.dqn.eps_end=0.2",
        "correction.dqn.eps_fraction=0.5", "correction.dqn.lr=1e-2"]


@pytest.fixture(scope="module")
def loop_run(tmp_path_factory):
    """Train the short loop once, recording the networks after every iteration, the gamma
    of every gradient step and what each step stored."""
    cfg = compose(LOOP + [f"paths.outputs={tmp_path_factory.mktemp('loop')}"])
    rec = {"gammas": [], "nets": None, "after": [], "env": [], "stored": []}
    real_make, real_step, real_grad = (dqn_mod.make_networks, TrafficBatch.step,
                                       dqn_mod.gradient_step)
    real_add = ReplayBuffer.add

    def make_networks(dqn, device, *args):
        rec["nets"] = real_make(dqn, device, *args)
        return rec["nets"]

    def gradient_step(batch, q_net, target_net, optimizer, w_c, gamma, *args):
        rec["gammas"].append(gamma)
        return real_grad(batch, q_net, target_net, optimizer, w_c, gamma, *args)

    def step(self, actions):
        out = real_step(self, actions)
        rec["env"].append((out[1].copy(), out[2].copy()))
        return out

    def add(self, *args):
        rec["stored"].append(np.asarray(args[-1]).copy())
        return real_add(self, *args)

    def on_step(step):
        q_net, target, _ = rec["nets"]
        same = all(torch.equal(a, b) for a, b in zip(q_net.state_dict().values(),
                                                     target.state_dict().values(), strict=True))
        rec["after"].append((step, same))

    mp = pytest.MonkeyPatch()
    mp.setattr(dqn_mod, "make_networks", make_networks)
    mp.setattr(dqn_mod, "gradient_step", gradient_step)
    mp.setattr(TrafficBatch, "step", step)
    mp.setattr(ReplayBuffer, "add", add)
    try:
        result = dqn_mod.train(cfg, FlatTable(), progress=False, on_step=on_step)
    finally:
        mp.undo()
    return cfg, result, rec


def test_target_equals_online_right_after_each_sync(loop_run):
    cfg, result, rec = loop_run
    d = cfg.correction.dqn
    n_envs, sync = int(cfg.correction.env.n_envs), int(d.target_update)
    checked = 0
    for step, same in rec["after"]:
        prev = step - n_envs
        if step > int(d.learning_starts) and step // sync > prev // sync:
            assert same, f"target not synced at step {step}"
            checked += 1
        elif step > int(d.learning_starts) + n_envs:
            # between copies the online network has moved on
            assert not same, f"target equals online between syncs at step {step}"
    assert checked >= 8 and result.updates > 50


def test_discount_is_passed_through(loop_run):
    cfg, result, rec = loop_run
    assert len(rec["gammas"]) == result.updates > 0
    np.testing.assert_allclose(rec["gammas"], 0.77, rtol=1e-12)


def test_epsilon_reaches_eps_end_at_eps_fraction(loop_run):
    cfg, result, _ = loop_run
    d = cfg.correction.dqn
    log = result.log
    eps_steps = float(d.eps_fraction) * int(d.total_steps)     # 300 environment steps
    # a log row at step s records the epsilon of the iteration that began at s - n_envs
    begin = log["step"] - int(cfg.correction.env.n_envs)
    expect = np.where(begin >= eps_steps, float(d.eps_end),
                      float(d.eps_start) + (float(d.eps_end) - float(d.eps_start))
                      * np.minimum(begin / eps_steps, 1.0))
    np.testing.assert_allclose(log["epsilon"], expect, rtol=0, atol=1e-12)
    assert log["epsilon"].iloc[0] == pytest.approx(0.9)
    assert log.loc[begin == 148, "epsilon"].item() == pytest.approx(0.9 - 0.7 * 148 / 300)
    np.testing.assert_allclose(log.loc[begin >= 300, "epsilon"], 0.2, rtol=1e-12)


def test_truncation_is_not_stored_as_terminal(loop_run):
    _, _, rec = loop_run
    term = np.concatenate([t for t, _ in rec["env"]])
    trunc = np.concatenate([u for _, u in rec["env"]])
    stored = np.concatenate(rec["stored"])
    assert trunc.sum() >= 50                    # max_steps = 7: many truncated episodes
    np.testing.assert_array_equal(stored, term.astype(stored.dtype))
    assert not stored[trunc].any()


def fill(buf, n, rng):
    for _ in range(n // 10):
        buf.add(rng.random((10, OBS_DIM)), rng.random((10, N_ACTIONS)),
                rng.integers(0, N_ACTIONS, 10), rng.random(10), rng.random((10, OBS_DIM)),
                rng.random((10, N_ACTIONS)), np.zeros(10))


@pytest.mark.parametrize("prioritized", [False, True])
@pytest.mark.parametrize("added", [300, 1300])      # part full, and wrapped around
def test_replay_samples_uniformly_over_the_stored_indices(prioritized, added):
    """Chi-square goodness of fit of 60 000 sampled indices against uniform over the stored
    ones (equal priorities: the prioritized buffer is uniform too); fixed seed."""
    capacity, batch = 1000, 64
    rng = np.random.default_rng(12)
    buf = (PrioritizedReplayBuffer(capacity, rng) if prioritized
           else ReplayBuffer(capacity, rng))
    fill(buf, added, np.random.default_rng(3))
    n = min(added, capacity)
    assert len(buf) == n
    idx = np.concatenate([buf.sample(batch)["index"] for _ in range(60_000 // batch)])
    assert idx.min() >= 0 and idx.max() < n
    counts = np.bincount(idx, minlength=n)
    chi2 = stats.chisquare(counts).statistic
    assert chi2 < stats.chi2.ppf(0.999, n - 1), chi2
    # both halves of the stored range are drawn about equally (not only the newest/oldest)
    half = counts[: n // 2].sum() / counts.sum()
    assert abs(half - (n // 2) / n) < 0.02


def test_logged_rates_are_counts_over_the_wall_time_between_rows(loop_run):
    """steps_per_s and updates_per_s of a log row are the environment steps and gradient
    updates since the previous row over the wall time since it (the wall_s difference; the
    first row: since the start)."""
    _, result, _ = loop_run
    log = result.log
    wall = np.diff(np.r_[0.0, log["wall_s"]])
    steps = np.diff(np.r_[0, log["step"]])
    updates = np.diff(np.r_[0, log["updates"]])
    assert np.all(wall > 0) and (updates > 0).sum() > 10
    np.testing.assert_allclose(log["steps_per_s"] * wall, steps, rtol=1e-6)
    np.testing.assert_allclose(log["updates_per_s"] * wall, updates, rtol=1e-6, atol=1e-9)


def test_log_row_before_any_finished_episode_is_nan_and_warns_nothing():
    """A log row with no finished episode has NaN episode statistics and emits no numpy
    warning (no 0/0); once episodes end, the row's statistics are worked out by hand
    (alert fraction: alerts over steps of the finished episodes)."""
    import warnings

    log = dqn_mod.TrainLog(None)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        row = log.write(4, 0, 0.9, 100.0, 0.0, 0.04)
    assert row["episodes"] == 0
    for key in ("episode_return", "episode_length", "nmac_per_episode", "arrival_rate",
                "alert_fraction", "td_loss", "q_mean"):
        assert np.isnan(row[key]), key
    log.episode_ends({"episode": {"r": np.array([1.0, -2.0]), "l": np.array([10, 30]),
                                  "nmac": np.array([0, 1]), "arrived": np.array([1, 0]),
                                  "alerts": np.array([3, 5])}})
    row = log.write(8, 0, 0.9, 100.0, 0.0, 0.08)
    assert row["episodes"] == 2
    assert (row["episode_return"], row["episode_length"]) == (-0.5, 20.0)
    assert (row["nmac_per_episode"], row["arrival_rate"]) == (0.5, 0.5)
    assert row["alert_fraction"] == pytest.approx(8 / 40)


class _Stop(Exception):
    pass


def test_checkpoint_every_zero_neither_resumes_nor_writes(tmp_path):
    """correction.dqn.checkpoint_every=0 (never): a training given a checkpoint path starts
    from step 0 even where a checkpoint of the same key lies there, and leaves that file as
    it is; the same run with checkpointing on resumes from it (the checkpoint is valid)."""
    over = LOOP + ["correction.dqn.total_steps=100", "correction.dqn.learning_starts=40",
                   f"paths.outputs={tmp_path}"]
    path, key = tmp_path / "run.partial.pt", {"network": "k"}

    def stop(step):
        if step >= 60:
            raise _Stop

    every_20 = compose(over + ["correction.dqn.checkpoint_every=20"])
    with pytest.raises(_Stop):
        dqn_mod.train(every_20, FlatTable(), progress=False, checkpoint_path=path,
                      checkpoint_key=key, on_step=stop)
    written = path.read_bytes()
    off = dqn_mod.train(compose(over + ["correction.dqn.checkpoint_every=0"]), FlatTable(),
                        progress=False, checkpoint_path=path, checkpoint_key=key)
    assert off.resumed_from == 0 and off.steps == 100
    assert path.read_bytes() == written
    on = dqn_mod.train(every_20, FlatTable(), progress=False, checkpoint_path=path,
                       checkpoint_key=key)
    assert on.resumed_from == 60 and on.steps == 100


# -- survivors of the second sampled mutmut run (seed 1; docs/reference/testing.md) ----------------

class BiasNet(torch.nn.Module):
    """A correction that is one learnable row, whatever the input."""

    def __init__(self, row):
        super().__init__()
        self.b = torch.nn.Parameter(torch.tensor(row, dtype=torch.float32))

    def forward(self, obs):
        return self.b.expand(obs.shape[0], -1)


def test_gradient_step_trains_the_sum_target_when_asked():
    """target "sum" (Qc = Q_lo + delta): one transition worked out by hand. Q_lo(s) = 1..6,
    delta = 0.5, a = 2: Qc(s, a) = 3.5; y = 2.5 + 0.5 * max(Q_lo(s') + 0) = 3.0; td = -0.5,
    Huber loss 0.125 (the weighted target at w_c = 0.5 would give Qc = 1.75, loss 0.5). One
    SGD step at lr 1 moves delta(a) by -(Qc - y) = -0.5, to 0."""
    q_net, target_net = BiasNet([0.5] * 6), BiasNet([0.0] * 6)
    batch = {"obs": torch.zeros(1, OBS_DIM), "next_obs": torch.zeros(1, OBS_DIM),
             "q_lo": torch.tensor([[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]]),
             "next_q_lo": torch.tensor([[0.0, 0.0, 0.0, 0.0, 0.0, 1.0]]),
             "action": torch.tensor([2]), "reward": torch.tensor([2.5]),
             "terminated": torch.tensor([0.0]), "weight": torch.tensor([1.0])}
    opt = torch.optim.SGD(q_net.parameters(), lr=1.0)
    loss, q_mean, td = dqn_mod.gradient_step(batch, q_net, target_net, opt, 0.5, 0.5, False,
                                             1.0, 100.0, "sum")
    assert (loss, q_mean) == (pytest.approx(0.125), pytest.approx(3.5))
    np.testing.assert_allclose(td, [-0.5], rtol=1e-6)
    np.testing.assert_allclose(q_net.b.detach().numpy(), [0.5, 0.5, 0.0, 0.5, 0.5, 0.5],
                               atol=1e-6)


def test_separate_chooser_gives_the_joint_loss_and_gradients_to_rounding():
    """correction.dqn.chooser: the online network values s' in its own pass without gradient
    (separate) or beside s (joint); the loss, the chosen actions and the gradients are the
    same up to the rounding of summing 512 rows instead of 1,024 (half of them zero), and
    without double Q the chooser has no say."""
    from dac.correction.network import CorrectionNet

    torch.manual_seed(4)
    q_net, target_net = CorrectionNet(), CorrectionNet()
    rng = np.random.default_rng(3)
    n = 512
    batch = {"obs": torch.rand(n, OBS_DIM), "next_obs": torch.rand(n, OBS_DIM),
             "q_lo": -torch.rand(n, N_ACTIONS), "next_q_lo": -torch.rand(n, N_ACTIONS),
             "action": torch.from_numpy(rng.integers(0, N_ACTIONS, n)),
             "reward": torch.rand(n), "terminated": (torch.rand(n) < 0.1).float(),
             "weight": torch.ones(n)}
    grads, losses = {}, {}
    for chooser in dqn_mod.CHOOSERS:
        q_net.zero_grad()
        loss, td, q_sa = dqn_mod.td_loss(batch, q_net, target_net, 0.25, 0.99, True, 1.0,
                                         chooser=chooser)
        loss.backward()
        losses[chooser] = (loss.item(), td)
        grads[chooser] = [p.grad.clone() for p in q_net.parameters()]
    (l_joint, td_joint), (l_sep, td_sep) = losses["joint"], losses["separate"]
    assert l_sep == pytest.approx(l_joint, rel=1e-6)
    torch.testing.assert_close(td_sep, td_joint, rtol=1e-5, atol=1e-6)
    for g_sep, g_joint in zip(grads["separate"], grads["joint"], strict=True):
        torch.testing.assert_close(g_sep, g_joint, rtol=1e-4, atol=1e-6)
    # a chooser that took the target network instead would change the targets
    plain = dqn_mod.td_loss(batch, q_net, target_net, 0.25, 0.99, False, 1.0)[0].item()
    assert plain != pytest.approx(l_sep, rel=1e-6)
    bad = compose([*LOOP, "correction.dqn.chooser=both"])
    with pytest.raises(Exception, match="correction.dqn.chooser"):
        dqn_mod.train(bad, FlatTable(), progress=False)


@pytest.mark.parametrize("grad_clip", [1e-3, 1e3])   # clipping every step / never
def test_fused_adam_step_is_the_optimizer_step_bit_for_bit(grad_clip):
    """`FusedAdamStep` (the training loop's clip + Adam step) against the public
    `clip_grad_norm_` + `Adam.step()`: 6 updates of two copies of one network on the same
    batches give the same weights and Adam state, bit for bit; an Adam that is not fused
    takes the public calls."""
    from dac.correction.network import CorrectionNet

    def batch(rng, n=64):
        return {"obs": torch.from_numpy(rng.random((n, OBS_DIM), dtype=np.float32)),
                "next_obs": torch.from_numpy(rng.random((n, OBS_DIM), dtype=np.float32)),
                "q_lo": -torch.from_numpy(rng.random((n, N_ACTIONS), dtype=np.float32)),
                "next_q_lo": -torch.from_numpy(rng.random((n, N_ACTIONS), dtype=np.float32)),
                "action": torch.from_numpy(rng.integers(0, N_ACTIONS, n)),
                "reward": torch.from_numpy(rng.random(n, dtype=np.float32)),
                "terminated": torch.zeros(n), "weight": torch.ones(n)}

    torch.manual_seed(5)
    nets = [CorrectionNet(hidden=(16, 8)) for _ in range(2)]
    nets[1].load_state_dict(nets[0].state_dict())
    target = CorrectionNet(hidden=(16, 8))
    opts = [torch.optim.Adam(n.parameters(), lr=1e-2, fused=True) for n in nets]
    stepper = dqn_mod.FusedAdamStep(opts[1], nets[1].parameters())
    for k in range(6):
        b = batch(np.random.default_rng(k))
        dqn_mod.gradient_step(b, nets[0], target, opts[0], 0.25, 0.9, True, 1.0, grad_clip)
        dqn_mod.gradient_step(b, nets[1], target, opts[1], 0.25, 0.9, True, 1.0, grad_clip,
                              "weighted", "joint", stepper)
    assert stepper._state is not None        # the direct kernels ran (steps 2-6)
    for a, b in zip(nets[0].parameters(), nets[1].parameters(), strict=True):
        assert torch.equal(a, b)
        sa, sb = opts[0].state[a], opts[1].state[b]
        assert all(torch.equal(sa[key], sb[key]) for key in ("exp_avg", "exp_avg_sq", "step"))
    assert float(opts[1].state[next(nets[1].parameters())]["step"]) == 6.0
    # a non-fused Adam: the public calls, every step
    plain = torch.optim.Adam(nets[1].parameters(), lr=1e-2)
    fallback = dqn_mod.FusedAdamStep(plain, nets[1].parameters())
    for k in range(2):
        dqn_mod.gradient_step(batch(np.random.default_rng(k)), nets[1], target, plain, 0.25,
                              0.9, True, 1.0, grad_clip, "weighted", "joint", fallback)
    assert fallback._state is None
