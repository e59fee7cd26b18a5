"""Guards of the replay buffers (dac.correction.replay): the config's prioritized settings,
checkpointing of the prioritized buffer, and the device and dtype of a sampled batch."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from dac.cas.encoding import OBS_DIM
from dac.core.config import compose
from dac.correction.dqn import td_loss
from dac.correction.network import CorrectionNet
from dac.correction.replay import PrioritizedReplayBuffer, ReplayBuffer, make_buffer
from dac.table.mdp import N_ACTIONS


def add_random(buf, m, rng):
    """Add `m` random transitions in one batch; returns their indices."""
    return buf.add(rng.random((m, OBS_DIM)), rng.random((m, N_ACTIONS)),
                   rng.integers(0, N_ACTIONS, m), rng.random(m), rng.random((m, OBS_DIM)),
                   rng.random((m, N_ACTIONS)), np.zeros(m))


def test_make_buffer_builds_the_configured_prioritized_buffer():
    """correction.dqn.prioritized=true gives a prioritized buffer of buffer_size transitions
    whose sampling frequencies and importance weights follow per_alpha, per_beta and per_eps:
    P(i) ~ (|td_i| + eps)^alpha, w_i = (N P(i))^-beta / max_j w_j, worked out by hand."""
    cfg = compose(["correction.dqn.prioritized=true", "correction.dqn.buffer_size=5",
                   "correction.dqn.per_alpha=0.5", "correction.dqn.per_beta=0.7",
                   "correction.dqn.per_eps=0.25"])
    buf = make_buffer(cfg.correction.dqn, np.random.default_rng(4))
    assert isinstance(buf, PrioritizedReplayBuffer)
    add_random(buf, 7, np.random.default_rng(0))
    assert len(buf) == 5                          # 7 added, the ring holds buffer_size
    buf.update_priorities(np.arange(5), np.array([0.75, 1.75, 3.75, -8.75, 0.0]))
    # p = |td| + 0.25 = 1, 2, 4, 9, 0.25; p^0.5 = 1, sqrt 2, 2, 3, 0.5
    q = np.array([1.0, np.sqrt(2.0), 2.0, 3.0, 0.5])
    batch = buf.sample(200)
    counts = np.bincount(batch["index"], minlength=5)
    # stratified sampling: each index drawn 200 P(i) times, give or take one
    assert np.all(np.abs(counts - 200 * q / q.sum()) <= 1.0), counts
    # every index is in the batch, so the largest weight is that of the smallest priority
    expect = (q / q.min()) ** -0.7
    np.testing.assert_allclose(batch["weight"].numpy(), expect[batch["index"]], rtol=1e-6)
    assert expect[3] == pytest.approx(6.0 ** -0.7)


def test_prioritized_buffer_resumes_from_its_checkpoint(tmp_path):
    """A prioritized buffer restored from its state_dict (through torch.save, as a training
    checkpoint stores it) samples the same indices and weights as the original, and gives a
    new transition the same (largest so far) priority."""
    alpha = 0.6
    a = PrioritizedReplayBuffer(8, np.random.default_rng(0), alpha=alpha, eps=0.1)
    add_random(a, 10, np.random.default_rng(1))
    a.update_priorities(np.array([0, 3, 5]), np.array([5.0, -0.3, 0.0]))
    torch.save(a.state_dict(), tmp_path / "buf.pt")
    b = PrioritizedReplayBuffer(8, np.random.default_rng(99), alpha=alpha, eps=0.1)
    b.load_state_dict(torch.load(tmp_path / "buf.pt", weights_only=False))
    for buf in (a, b):
        new = add_random(buf, 1, np.random.default_rng(2))
        # the new transition gets the largest priority seen: |5| + 0.1
        assert buf.tree[new[0] + buf.leaves] == pytest.approx(5.1 ** alpha)
    np.testing.assert_array_equal(a.tree, b.tree)
    sa, sb = a.sample(32), b.sample(32)
    np.testing.assert_array_equal(sa["index"], sb["index"])
    assert torch.equal(sa["weight"], sb["weight"])


@pytest.mark.parametrize("cls", [ReplayBuffer, PrioritizedReplayBuffer])
def test_sampled_batch_lives_on_the_buffers_device(cls):
    """Every tensor of a sampled batch (the importance weights included) is on the device the
    buffer was made for. The meta device stands in for a GPU, so this runs on any machine."""
    buf = cls(20, np.random.default_rng(0), device="meta")
    add_random(buf, 12, np.random.default_rng(1))
    batch = buf.sample(6)
    devices = {k: v.device for k, v in batch.items() if torch.is_tensor(v)}
    assert set(devices) == {"obs", "q_lo", "action", "reward", "next_obs", "next_q_lo",
                            "terminated", "weight"}
    assert set(devices.values()) == {torch.device("meta")}, devices


def test_prioritized_batch_has_the_uniform_dtypes_and_a_float32_loss():
    """A prioritized batch is interchangeable with a uniform one: the same dtype for every
    tensor (float32 weights), so the TD loss stays float32 (no silent float64 promotion)."""
    uni, per = (cls(20, np.random.default_rng(0)) for cls in (ReplayBuffer,
                                                              PrioritizedReplayBuffer))
    for buf in (uni, per):
        add_random(buf, 12, np.random.default_rng(1))
    per.update_priorities(np.arange(12), np.linspace(0.1, 3.0, 12))
    bu, bp = uni.sample(8), per.sample(8)
    dtypes = {k: v.dtype for k, v in bu.items() if torch.is_tensor(v)}
    assert {k: v.dtype for k, v in bp.items() if torch.is_tensor(v)} == dtypes
    assert dtypes["weight"] == torch.float32
    assert not torch.all(bp["weight"] == 1.0)     # the weights are not the uniform ones
    net = CorrectionNet(hidden=(8,))
    loss, _, _ = td_loss(bp, net, net, 0.5, 0.9, True, 1.0)
    assert loss.dtype == torch.float32


# -- survivors of the second sampled mutmut run (seed 1) ---------------------------------------

class ZeroDraws:
    """A generator whose uniform draws are all 0.0 (a value numpy's `random` can return)."""

    def random(self, n):
        return np.zeros(n)


def test_prioritized_sampling_never_draws_a_zero_priority_transition():
    """Leaf i owns the half-open interval [sum_{j<i} p_j, sum_{j<=i} p_j) of the sum tree.
    Priorities 0, 1, 1, 1 (eps = 0) and stratified draws u = 0, 1, 2 (all uniform draws 0):
    the strata pick transitions 1, 2, 3, never the zero-priority transition 0."""
    buf = PrioritizedReplayBuffer(4, ZeroDraws(), alpha=1.0, beta=0.5, eps=0.0)
    add_random(buf, 4, np.random.default_rng(0))
    buf.update_priorities(np.arange(4), np.array([0.0, 1.0, 1.0, 1.0]))
    batch = buf.sample(3)
    assert batch["index"].tolist() == [1, 2, 3]
    np.testing.assert_allclose(batch["weight"].numpy(), 1.0)


@pytest.mark.parametrize("cls", [ReplayBuffer, PrioritizedReplayBuffer])
def test_resuming_into_a_buffer_of_another_size_is_refused(cls):
    """A replay checkpoint of capacity 8 loaded into a buffer of 16 raises a ValueError that
    gives both sizes and names correction.dqn.buffer_size."""
    a = cls(8, np.random.default_rng(0))
    add_random(a, 3, np.random.default_rng(1))
    b = cls(16, np.random.default_rng(0))
    with pytest.raises(ValueError, match=r"capacity 8, correction\.dqn\.buffer_size is 16"):
        b.load_state_dict(a.state_dict())


def test_sampled_fields_are_the_stored_transitions():
    """The fields share one float32 array; a batch gives, per drawn index, exactly the
    transition stored there (action as int64), and a checkpoint holds int64 actions."""
    rng = np.random.default_rng(8)
    buf = ReplayBuffer(50, np.random.default_rng(1))
    m = 70   # wraps around: the last 50 are kept
    fields = dict(obs=rng.random((m, OBS_DIM), dtype=np.float32),
                  q_lo=rng.random((m, N_ACTIONS), dtype=np.float32),
                  action=rng.integers(0, N_ACTIONS, m), reward=rng.random(m, dtype=np.float32),
                  next_obs=rng.random((m, OBS_DIM), dtype=np.float32),
                  next_q_lo=rng.random((m, N_ACTIONS), dtype=np.float32),
                  terminated=(rng.random(m) < 0.5).astype(np.float32))
    for a in range(0, m, 7):
        buf.add(*(v[a:a + 7] for v in fields.values()))
    batch = buf.sample(200)
    slot = batch["index"]
    # slot s holds the transition added last there: s + 50 if that was added, else s
    src = np.where(slot + 50 < m, slot + 50, slot)
    for name, values in fields.items():
        got = batch[name].numpy()
        np.testing.assert_array_equal(got, values[src], err_msg=name)
    assert batch["action"].dtype == torch.int64
    assert batch["obs"].is_contiguous() and batch["next_obs"].is_contiguous()
    assert buf.state_dict()["action"].dtype == np.int64
