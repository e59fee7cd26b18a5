"""The attention encoding and network of the deep correction (issue 37): an encoder over the
K nearest sensed intruders, a permutation-invariant network over them, its Q_lo, reward,
training and flight. Each test names the change to the source it was checked against."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from dac.cas.encoding import SLOT_DIM, Encoder, empty_q, slot_q_lo
from dac.core.config import ConfigError, compose
from dac.core.geometry import relative_state
from dac.correction.network import AttentionCorrectionNet, build_network, load_network
from dac.correction.policy import CorrectedCAS, all_q_lo

K = 6


def _net(seed=0, k=K, **kw):
    torch.manual_seed(seed)
    return AttentionCorrectionNet(k, embed=16, heads=4, hidden=(16,), **kw).eval()


def _obs(rng, n=32, k=K, p_present=0.6):
    """Random attention inputs: (n, 6 k + 3) float32 with random presence flags, the values
    of absent slots zeroed (as the encoder gives them)."""
    present = rng.random((n, k)) < p_present
    present[0] = False                       # one ownship senses nobody
    slots = rng.random((n, k, SLOT_DIM)) * present[..., None]
    dest = rng.uniform(-1, 1, (n, 3))
    x = np.concatenate([slots.reshape(n, -1), present, dest], axis=1).astype(np.float32)
    return torch.from_numpy(x), slots, present, dest


def _assemble(slots, present, dest):
    n = slots.shape[0]
    return torch.from_numpy(np.concatenate([slots.reshape(n, -1), present, dest],
                                           axis=1).astype(np.float32))


# -- the network -------------------------------------------------------------------------

@pytest.mark.parametrize("dueling", [True, False])
def test_network_is_invariant_to_the_order_of_the_intruders(dueling):
    """A random permutation of each ownship's slots, with their presence flags, gives the
    same corrections. Mutation tried: a score bias by slot index (`score + arange(K)`)."""
    rng = np.random.default_rng(1)
    net = _net(dueling=dueling)
    x, slots, present, dest = _obs(rng)
    perm = np.argsort(rng.random(present.shape), axis=1)
    rows = np.arange(slots.shape[0])[:, None]
    y = _assemble(slots[rows, perm], present[rows, perm], dest)
    with torch.no_grad():
        torch.testing.assert_close(net(y), net(x), rtol=1e-5, atol=1e-6)
        # the encoder's nearest-first order is not what the network reads: reversing it too
        assert not torch.equal(x, _assemble(slots[:, ::-1], present[:, ::-1], dest))
        torch.testing.assert_close(net(_assemble(slots[:, ::-1], present[:, ::-1], dest)),
                                   net(x), rtol=1e-5, atol=1e-6)


def test_network_ignores_absent_slots():
    """Whatever an absent slot holds changes no output, bit for bit (also for an ownship with
    no intruder). Mutations tried: no -inf on the absent slots' scores; no `* mask` on the
    weights (then the ownship with none pools its absent slots' values)."""
    rng = np.random.default_rng(2)
    net = _net()
    x, slots, present, dest = _obs(rng)
    junk = slots + rng.normal(0, 50, slots.shape) * ~present[..., None]
    assert not np.array_equal(junk, slots)
    with torch.no_grad():
        assert torch.equal(net(_assemble(junk, present, dest)), net(x))


def test_no_intruder_gives_finite_values_and_gradients():
    """An all-absent row (an all-masked softmax) gives finite corrections and gradients.
    Mutation tried: no zero scores for a row with no intruder (softmax of all -inf: NaN)."""
    net = AttentionCorrectionNet(K, embed=8, heads=2, hidden=(8,))
    x = torch.zeros(3, K * (SLOT_DIM + 1) + 3)
    x[:, -3:] = torch.tensor([0.1, 0.5, 0.5])
    out = net(x)
    assert torch.isfinite(out).all()
    out.sum().backward()
    assert all(torch.isfinite(p.grad).all() for p in net.parameters() if p.grad is not None)


def test_network_choice_and_its_errors():
    """`correction=attention` builds the attention network for its 6 K + 3-value input (K 8:
    51 values); the
    attention network on a 4-slot encoding, an unknown network and heads that do not divide
    embed fail naming their key."""
    cfg = compose(["correction=attention"])
    enc = Encoder.from_config(cfg.correction)
    assert (enc.n_slots, enc.obs_dim) == (8, 51)
    net = build_network(cfg.correction.dqn, enc)
    assert isinstance(net, AttentionCorrectionNet) and net.arch["obs_dim"] == 51
    closest = Encoder.from_config(compose(["correction=closest"]).correction)
    with pytest.raises(ConfigError, match="correction.dqn.network.*attention"):
        build_network(cfg.correction.dqn, closest)
    cfg.correction.dqn.network = "transformer"
    with pytest.raises(ConfigError, match="correction.dqn.network.*mlp, attention"):
        build_network(cfg.correction.dqn, enc)
    with pytest.raises(ConfigError, match="correction.dqn.heads"):
        AttentionCorrectionNet(4, embed=10, heads=4)


# -- the encoder -------------------------------------------------------------------------

def _place(intruders, own=(0.0, 0.0)):
    """Pairwise states of one ownship heading east against intruders at (x, y) heading west."""
    xy = np.asarray(intruders, dtype=float)
    n = xy.shape[0]
    return relative_state(np.tile(own, (n, 1)), np.zeros(n), np.full(n, 50.0), xy,
                          np.full(n, np.pi), np.full(n, 50.0))


def test_encoder_keeps_the_nearest_k_nearest_first():
    """8 sensed intruders and one beyond range: the K = 6 nearest in range, nearest first;
    a second ownship with 2 sensed (and one beyond range) fills 2 slots, zeros elsewhere;
    the layout is K x 5 scaled slots, K flags, 3 destination features. Mutations tried:
    `rank < N_SLOTS` (4 kept); no sensing-range filter; the flags left out of the input."""
    enc = Encoder("attention", sensing_range=1000.0, max_intruders=K)
    ranges = np.array([900.0, 150.0, 1100.0, 700.0, 300.0, 500.0, 820.0, 60.0, 400.0])
    angle = np.linspace(0.3, 5.9, ranges.size)
    a = _place(np.column_stack([ranges * np.cos(angle), ranges * np.sin(angle)]))
    b = _place([[0.0, 250.0], [0.0, -120.0], [1050.0, 0.0]])
    states = np.concatenate([a, b])
    owner = np.r_[np.zeros(len(a), int), np.ones(len(b), int)]
    mix = np.random.default_rng(3).permutation(len(states))       # pairs in any order
    dest = np.array([[0.5, 4000.0, 4010.0], [-0.5, 2000.0, 2000.0]])
    obs, slots, present = enc.encode(states[mix], owner[mix], 2, dest)
    keep = np.argsort(ranges)[:K]
    assert ranges[keep].max() < 1000.0
    np.testing.assert_array_equal(slots[0], a[keep])
    np.testing.assert_array_equal(present, [[True] * K, [True, True] + [False] * (K - 2)])
    np.testing.assert_array_equal(slots[1, :2], b[[1, 0]])
    assert not slots[1, 2:].any()
    assert obs.shape == (2, enc.obs_dim) == (2, 6 * K + 3) and obs.dtype == np.float32
    np.testing.assert_allclose(obs[:, :K * 5].reshape(2, K, 5),
                               slots / [1000.0, 2 * np.pi, 2 * np.pi, 50.0, 50.0], rtol=1e-6)
    np.testing.assert_array_equal(obs[:, K * 5:K * 6], present.astype(np.float32))
    np.testing.assert_allclose(obs[:, -3:], dest / [np.pi, 1e4, 1e4], rtol=1e-6)


# -- Q_lo and the reward -----------------------------------------------------------------

def test_q_lo_is_vicas_multi_max_min_over_the_sensed_intruders(small_table):
    """slot_q_lo over the K slots is the min over every sensed intruder (at most K) of the
    table's own Q rows, the terminal row for none: VICASMulti's fusion (and `all_q_lo`).
    Mutation tried: slot_q_lo fusing only the first 4 slots."""
    rng = np.random.default_rng(4)
    n_own, m = 6, 40
    enc = Encoder("attention", sensing_range=1000.0, max_intruders=16)
    own = np.sort(rng.integers(1, n_own - 1, m))       # ownship 0 senses nobody
    states = np.column_stack([rng.uniform(20, 1300, m), rng.uniform(0, 2 * np.pi, (m, 2)),
                              np.full((m, 2), 50.0)])
    # the last ownship: 4 near intruders behind, flying away, then a far one head-on (the
    # most threatening, so the 4 nearest alone give another Q_lo)
    placed = np.array([[500, np.pi, np.pi, 50, 50], [520, 0.9 * np.pi, np.pi, 50, 50],
                       [540, 1.1 * np.pi, np.pi, 50, 50], [560, np.pi, 0.95 * np.pi, 50, 50],
                       [650, 0.0, np.pi, 50, 50]])
    q5 = small_table.q_values(placed)
    assert np.abs(q5[:4].min(axis=0) - q5.min(axis=0)).max() > 0.1
    states = np.concatenate([states, placed])
    own = np.r_[own, np.full(len(placed), n_own - 1)]
    _, slots, present = enc.encode(states, own, n_own, np.zeros((n_own, 3)))
    got = slot_q_lo(small_table, slots, present)
    q = small_table.q_values(states)
    for i in range(n_own):
        rows = q[(own == i) & (states[:, 0] <= 1000.0)]
        assert rows.shape[0] <= 16
        want = rows.min(axis=0) if rows.shape[0] else empty_q(small_table)
        np.testing.assert_allclose(got[i], want, rtol=0, atol=1e-12)
    assert (present.sum(axis=1) > 4).any()             # more than the paper's 4 slots count
    np.testing.assert_allclose(got, all_q_lo(small_table, states, own, n_own, 1000.0),
                               rtol=0, atol=1e-12)


def _placed_env(cfg, table, intruders):
    from dac.correction.env import EnvParams, TrafficBatch

    env = TrafficBatch(EnvParams.from_config(cfg), table, 1, np.random.default_rng(0))
    env.reset()
    env.own_xy[:] = 0.0
    env.own_h[:] = 0.3
    env.dest[:] = (5000.0, 0.0)
    env.prev_dist[:] = 5010.0
    env.alive[:] = False
    for k, xy in enumerate(intruders):
        env.int_xy[0, k] = xy
        env.int_h[0, k] = np.pi
        env.int_v[0, k] = 50.0
        env.alive[0, k] = True
    env._observe()
    return env


def test_reward_of_attention_is_the_closest_encodings(small_table):
    """On the same state (7 intruders, all close) the attention encoding's correction reward
    is the closest encoding's, its first 4 slots closest's 4. Mutation tried: no `[:, :4]`
    in correction_reward (the closeness of all 7 summed)."""
    base = ["experiment=correction_smoke", "mdp=small"]
    intruders = [(100.0 * (k + 1), 30.0 * k) for k in range(7)]
    att = _placed_env(compose(base + ["correction=attention"]), small_table, intruders)
    clo = _placed_env(compose(base + ["correction=closest"]), small_table, intruders)
    assert att.present.sum() == 7 and clo.present.sum() == 4
    np.testing.assert_array_equal(att.slots[:, :4], clo.slots)
    for a in range(6):
        np.testing.assert_array_equal(att._reward(np.array([a]))[0],
                                      clo._reward(np.array([a]))[0])


# -- training and flight -----------------------------------------------------------------

TINY = ["experiment=correction_smoke", "correction=attention", "correction.env.n_envs=4",
        "correction.env.max_steps=30", "correction.dqn.total_steps=320",
        "correction.dqn.learning_starts=80", "correction.dqn.batch_size=16",
        "correction.dqn.train_freq=4", "correction.dqn.target_update=64",
        "correction.dqn.buffer_size=400", "correction.dqn.log_every=80",
        "correction.dqn.embed=8", "correction.dqn.heads=2", "correction.dqn.hidden=[8]"]


def test_tiny_training_is_deterministic_and_its_network_loads_back(tmp_path, small_table):
    """Two trainings of one seed give the same weights, bit for bit; the artifact
    `load_or_train` writes loads back as the attention network with the same outputs.
    Mutations tried: an unseeded query initialisation (np.random); load_network building
    the MLP for every arch."""
    from dac.correction.dqn import train
    from dac.correction.policy import load_or_train

    cfg = compose(TINY + [f"paths.outputs={tmp_path}"])
    net, path, cached = load_or_train(cfg, small_table, progress=False)
    assert not cached and isinstance(net, AttentionCorrectionNet)
    again = train(cfg, small_table, progress=False).net
    a, b = net.state_dict(), again.state_dict()
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    back, extra = load_network(path)
    assert isinstance(back, AttentionCorrectionNet) and extra["complete"]
    x, *_ = _obs(np.random.default_rng(5), k=int(cfg.correction.max_intruders))
    with torch.no_grad():
        assert torch.equal(back(x), again(x))


def test_corrected_attention_flies_the_numpy_path_and_refuses_the_numba_forward():
    """The attention CAS flies the numpy reference on the numba backend (the compiled step
    has the 4-slot encodings only: no airspace_step, no compiled advice), and
    cas.forward=numba fails naming the key and its valid choice. Mutation tried: the
    backend fallback removed (the compiled step would encode 4 closest slots)."""
    class Table:
        backend, grid = "numba", None
        q_terminal = np.zeros(6)

        def q_values(self, s):
            return np.zeros((np.asarray(s).reshape(-1, 5).shape[0], 6))

    enc = Encoder("attention", 1000.0, max_intruders=16)
    cas = CorrectedCAS("c", Table(), enc, _net(k=16), 0.5, backend="numba", dt=1.0)
    assert cas.backend == "numpy"
    assert cas.airspace_step(np.zeros((2, 2)), np.zeros(2), np.ones(2), 1000.0, 150.0,
                             ids=np.arange(2), dest=np.ones((2, 2))) is None
    with pytest.raises(ConfigError, match="correction.encoding"):
        cas.compiled_advice(np.zeros((0, 5)), np.zeros(3, np.int64), np.zeros((2, 3)))
    with pytest.raises(ConfigError, match=r"cas.forward='numba'.*torch"):
        CorrectedCAS("c", Table(), enc, _net(k=16), 0.5, forward="numba")
    with pytest.raises(ConfigError, match="correction.encoding.*99"):
        CorrectedCAS("c", Table(), Encoder("closest", 1000.0), _net(k=16), 0.5)


def test_corrected_attention_short_airspace_run(tmp_path, in_process):
    """`python -m dac.run cas=corrected_attention` trains its (tiny) network and flies a
    short airspace cell."""
    from dac.analysis.results import load_results

    args = ["cas=corrected_attention", "sim=airspace", "experiment=smoke", "rate=20",
            "sim.duration_s=60", "sim.n_initial=20", *TINY[2:], f"paths.outputs={tmp_path}"]
    res = in_process("dac.run", args)
    assert res.returncode == 0, res.stderr[-2000:]
    df = load_results(tmp_path)
    assert len(df) == 1 and df.cas.iloc[0] == "corrected_attention"
    assert df.flights_created.iloc[0] > 0 and df.nmac_paper.iloc[0] >= 0


def test_keys_leave_the_mlp_default_out_and_key_the_attention_network():
    """`correction.dqn.network: mlp` (absent from sector/closest) changes neither key of a
    corrected CAS when given; the attention network is keyed by its own keys, apart from
    closest's; attention's forward default (torch) stays out of its result key. Mutation
    tried: "network" dropped from _DQN_KEY_DEFAULTS (and from DEFAULT_FREE_KEYS)."""
    from dac.analysis.results import result_keys
    from dac.correction.policy import network_key

    base = result_keys(compose(["cas=corrected_closest", "rate=40"]))
    given = result_keys(compose(["cas=corrected_closest", "rate=40",
                                 "+correction.dqn.network=mlp"]))
    assert given == base
    att = compose(["cas=corrected_attention", "rate=40"])
    key = network_key(att)["correction"]
    assert key["encoding"] == "attention" and key["max_intruders"] == 8
    assert [key["dqn"][k] for k in ("network", "embed", "heads")] == ["attention", 16, 2]
    assert result_keys(att)["network_key"] != base["network_key"]
    assert "network" not in network_key(compose(["correction=attention",
                                                 "correction.dqn.network=mlp"]))["correction"]["dqn"]


def test_config_checks_refuse_the_numba_forward_and_a_slot_encoding_before_training():
    """The command-line checks (`dac.cli.checks.validate`) and the factory refuse
    cas.forward=numba and the attention network on a 4-slot encoding before any training,
    naming the key. Mutation tried: `_check_network` not called from `_check_cas`."""
    from dac.cli.checks import validate
    from dac.correction.policy import corrected_cas

    validate(compose(["cas=corrected_attention"]))
    numba = compose(["cas=corrected_attention", "cas.forward=numba"])
    with pytest.raises(ConfigError, match=r"^cas.forward='numba'.*torch"):
        validate(numba)
    with pytest.raises(ConfigError, match=r"^cas.forward='numba'"):
        corrected_cas(numba)          # before its table and network are built
    with pytest.raises(ConfigError, match=r"^correction.dqn.network='attention'.*mlp"):
        validate(compose(["correction=closest", "+correction.dqn.network=attention"]))


def test_gymnasium_env_of_the_attention_encoding(small_table):
    """The single-environment Gymnasium view passes gymnasium's checker with the 51-value
    input (its bounds hold the presence flags). Mutation tried: the flags left out of the
    observation space's bounds."""
    from gymnasium.utils.env_checker import check_env

    from dac.correction.env import make_env

    env = make_env(compose(["experiment=correction_smoke", "correction=attention"]), small_table)
    assert env.observation_space.shape == (51,)
    check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    for _ in range(40):
        obs, *_ = env.step(5)
        assert env.observation_space.contains(obs)


def test_cas_all_leaves_out_the_variants_marked_not_in_all():
    """`cas=all` (dac.run) and `study.cas: all` fly every CAS option but the variants beyond
    the paper (`cas.in_all: false`: not yet trained at full size), which fly when named; the
    marker is in no result key."""
    from dac.analysis.results import result_keys
    from dac.cli.entry import expand_all
    from dac.core.config import group_options
    from dac.study import _cas_list

    every = group_options("cas")
    beyond = {"corrected_attention", "corrected_closest_airspace", "corrected_attention_airspace"}
    assert beyond <= set(every)
    want = [c for c in every if c not in beyond]
    expanded = next(a for a in expand_all(["cas=all"]) if a.startswith("cas="))
    assert expanded == "cas=" + ",".join(want)
    assert _cas_list(compose([]).study) == want
    assert _cas_list(compose(["study.cas=[corrected_attention]"]).study) == ["corrected_attention"]
    cfg = compose(["cas=corrected_attention"])
    assert cfg.cas.in_all is False
    assert result_keys(cfg) == result_keys(compose(["cas=corrected_attention",
                                                    "cas.in_all=true"]))
