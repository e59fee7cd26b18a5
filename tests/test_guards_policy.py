"""Guards of the flown correction: the corrected value at an inner weight, the encoder's
configured scales, and the network artifact keys (docs/reference/testing.md)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from torch import nn

from dac.cas.encoding import Encoder
from dac.core.config import compose
from dac.correction.network import corrected_q
from dac.correction.policy import (
    CorrectedCAS,
    flown_network_key,
    flown_train_cfg,
    network_key,
    network_path,
)


class KnownDelta(nn.Module):
    """A 'network' whose correction is a fixed row, whatever the input."""

    def __init__(self, row):
        super().__init__()
        self.row = torch.tensor(row, dtype=torch.float32)

    def forward(self, obs):
        return self.row.expand(obs.shape[0], -1)


class RhoTable:
    """Q row depending on rho only: q = -(1000 / rho) * [1, 2, 3, 4, 5, 0.5]."""

    q_terminal = np.zeros(6)

    def q_values(self, states):
        s = np.asarray(states, dtype=float).reshape(-1, 5)
        return -(1000.0 / s[:, :1]) * np.array([1.0, 2.0, 3.0, 4.0, 5.0, 0.5])


Q_LO_ROW = -(1000.0 / 500.0) * np.array([1.0, 2.0, 3.0, 4.0, 5.0, 0.5])
DELTA = np.array([0.0, 3.0, 8.0, 1.0, 1.0, -1.0])


def test_flown_formula_at_inner_weight():
    """w_c = 0.3: q = 0.7 Q_lo + 0.3 delta, worked out by hand; its argmax differs from the
    one with the weights swapped (0.3 Q_lo + 0.7 delta)."""
    enc = Encoder("closest", sensing_range=1000.0)
    cas = CorrectedCAS("corrected_closest", RhoTable(), enc, KnownDelta(DELTA), 0.3,
                       q_lo="slots")
    states = np.array([[500.0, 1.0, 2.0, 50.0, 50.0]])
    dest = np.array([[0.1, 4000.0, 4050.0]])
    q, sensed = cas.corrected_values(states, np.array([0]), 1, dest)
    # hand-worked: 0.7 * (-2, -4, -6, -8, -10, -1) + 0.3 * (0, 3, 8, 1, 1, -1)
    expect = np.array([-1.4, -1.9, -1.8, -5.3, -6.7, -1.0])
    np.testing.assert_allclose(q[0], expect, atol=1e-6)
    np.testing.assert_allclose(q[0], 0.7 * Q_LO_ROW + 0.3 * DELTA, atol=1e-6)
    assert sensed[0]
    assert np.argmax(expect) == 5 and np.argmax(0.3 * Q_LO_ROW + 0.7 * DELTA) == 2
    # and the training's corrected value, the same formula
    got = corrected_q(KnownDelta(DELTA), torch.zeros(1, 23),
                      torch.tensor(Q_LO_ROW[None], dtype=torch.float32), 0.3)
    np.testing.assert_allclose(got.numpy()[0], expect, atol=1e-6)


def test_encoder_from_config_honours_every_scale():
    cfg = compose(["correction=closest", "correction.scale.rho=700",
                   "correction.scale.speed=20", "correction.scale.dest=5000",
                   "correction.sensing_range=900"])
    enc = Encoder.from_config(cfg.correction)
    assert (enc.scheme, enc.sensing_range, enc.rho_scale, enc.speed_scale, enc.dest_scale) == (
        "closest", 900.0, 700.0, 20.0, 5000.0)
    states = np.array([[350.0, np.pi / 2, np.pi, 40.0, 30.0],
                       [950.0, 0.0, 0.0, 50.0, 50.0]])      # beyond the 900 m range
    obs, _, present = enc.encode(states, np.array([0, 0]), 1,
                                 np.array([[np.pi / 2, 2500.0, 3000.0]]))
    hand = [350 / 700, 0.25, 0.5, 40 / 20, 30 / 20] + [0.0] * 15 + [0.5, 0.5, 0.6]
    np.testing.assert_allclose(obs[0], hand, rtol=1e-6)
    assert present[0].tolist() == [True, False, False, False]


def test_training_seeds_get_their_own_network():
    base = ["experiment=correction_smoke", "paths.outputs=/tmp/x"]
    p0 = network_path(compose(base + ["seed=0"]))
    p1 = network_path(compose(base + ["seed=1"]))
    assert p0 != p1
    assert network_path(compose(base + ["seed=0"])) == p0      # deterministic


def test_flown_network_follows_train_seed_not_traffic_seed():
    fly = ["experiment=correction_smoke", "cas=corrected_closest"]
    k = flown_network_key(compose(fly + ["seed=5", "cas.train_seed=0"]))
    assert k == network_key(compose(fly + ["seed=0"]))
    assert k != network_key(compose(fly + ["seed=5"]))
    # another traffic seed flies the same network; another training seed does not
    assert k == flown_network_key(compose(fly + ["seed=6", "cas.train_seed=0"]))
    assert k != flown_network_key(compose(fly + ["seed=5", "cas.train_seed=1"]))
    assert int(flown_train_cfg(compose(fly + ["seed=5", "cas.train_seed=2"])).seed) == 2


@pytest.mark.parametrize("w_c", [0.3])
def test_corrected_q_weights_are_not_swapped(w_c):
    q_lo = torch.tensor([[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]])
    got = corrected_q(KnownDelta([0.0, 1.0, 0.0, 0.0, 0.0, 0.0]), torch.zeros(1, 23), q_lo, w_c)
    np.testing.assert_allclose(got.numpy()[0], [1 - w_c, w_c, 0, 0, 0, 0], atol=1e-7)


class StateTable:
    """Q row depending on rho, theta and psi, so each pair's row is its own."""

    q_terminal = np.array([7.0, 6.0, 5.0, 4.0, 3.0, 2.0])

    def q_values(self, states):
        s = np.asarray(states, dtype=float).reshape(-1, 5)
        a = np.arange(6.0)
        return (-(s[:, :1] / 1000.0) * (a + 1.0) + np.sin(s[:, 1:2] + a)
                + np.cos(s[:, 2:3] * (a + 1.0)))


def test_all_q_lo_is_the_min_over_sensed_intruders_brute_force():
    """`all_q_lo` against a loop over ownships: the elementwise min of the rows of the
    intruders with rho <= the sensing range (the boundary included), the table's terminal
    row for an ownship that senses none; owners come unsorted."""
    from dac.correction.policy import all_q_lo

    rng = np.random.default_rng(7)
    sensing = 1000.0
    n_own, m = 6, 40
    states = np.column_stack([rng.uniform(100.0, 1600.0, m), rng.uniform(0, 2 * np.pi, m),
                              rng.uniform(0, 2 * np.pi, m), np.full(m, 50.0),
                              np.full(m, 50.0)])
    states[3, 0] = sensing                     # exactly at the range: sensed
    owner = rng.integers(0, n_own - 1, m)      # the last ownship has no pair at all
    owner[states[:, 0] > sensing] = rng.integers(0, n_own - 1, (states[:, 0] > sensing).sum())
    owner[owner == 2] = 1                      # ownship 2 has no pair either
    owner[3] = 4
    got = all_q_lo(StateTable(), states, owner, n_own, sensing)
    table = StateTable()
    for i in range(n_own):
        rows = [table.q_values(states[p])[0] for p in range(m)
                if owner[p] == i and states[p, 0] <= sensing]
        want = np.min(rows, axis=0) if rows else table.q_terminal
        np.testing.assert_array_equal(got[i], want)
    assert (owner == 4).any() and (states[owner == 1, 0] > sensing).any()


@pytest.mark.parametrize("extra", [{}, {"key": {"correction": {}}}, {"key": None}])
def test_a_network_without_its_training_weight_is_refused_naming_the_key(tmp_path, extra):
    from dac.core.config import ConfigError
    from dac.correction.network import CorrectionNet, save_network
    from dac.correction.policy import stored_training_weight

    path = tmp_path / "net.pt"
    save_network(CorrectionNet(4, 6, (8,), False), path, extra)
    with pytest.raises(ConfigError) as err:
        stored_training_weight(path)
    assert str(err.value) == (f"cas.w_c=training: the network at {path} records no training "
                              "weight (key.correction.w_c); give cas.w_c as a number in [0, 1]")
    save_network(CorrectionNet(4, 6, (8,), False), path, {"key": {"correction": {"w_c": 0.3}}})
    assert stored_training_weight(path) == 0.3


# -- survivors of the sampled mutmut run (docs/reference/testing.md) -------------------------------

class InputRecorder(nn.Module):
    """A zero correction that keeps every input batch it sees."""

    def __init__(self):
        super().__init__()
        self.inputs = []

    def forward(self, obs):
        self.inputs.append(obs.clone())
        return torch.zeros(obs.shape[0], 6)


def test_all_q_lo_with_nothing_sensed_is_the_terminal_row():
    """No pair in range (and no pair at all): every ownship gets the table's terminal row,
    the max-min fusion of an empty set."""
    from dac.correction.policy import all_q_lo

    far = np.array([[1500.0, 0.3, 0.2, 50.0, 50.0], [1001.0, 2.0, 1.0, 50.0, 50.0]])
    for states, owner in [(far, [0, 2]), (np.empty((0, 5)), np.empty(0, dtype=int))]:
        got = all_q_lo(StateTable(), states, owner, 3, 1000.0)
        np.testing.assert_array_equal(got, np.tile(StateTable.q_terminal, (3, 1)))


def test_all_q_lo_accepts_float_owner_ids():
    """Owner ids given as floats (as read back from a table) index the same ownships as the
    integer ids."""
    from dac.correction.policy import all_q_lo

    states = np.array([[500.0, 0.3, 0.2, 50.0, 50.0], [800.0, 2.0, 1.0, 50.0, 50.0],
                       [300.0, 4.0, 5.0, 50.0, 50.0]])
    want = all_q_lo(StateTable(), states, np.array([2, 0, 2]), 3, 1000.0)
    got = all_q_lo(StateTable(), states, np.array([2.0, 0.0, 2.0]), 3, 1000.0)
    np.testing.assert_array_equal(got, want)
    rows = StateTable().q_values(states)
    np.testing.assert_array_equal(want[2], np.minimum(rows[0], rows[2]))   # by hand


def test_route_dest_scale_divides_by_each_route_length():
    """dest_scale "route": the network's distance inputs are distance / the flight's route
    length (2500 / 5000, 3000 / 5000; 1000 / 2000, 1500 / 2000), not / 10 km; without route
    lengths it is refused naming sim.casim.dest_scale."""
    from dac.core.config import ConfigError

    net = InputRecorder()
    cas = CorrectedCAS("c", RhoTable(), Encoder("closest", sensing_range=1000.0), net, 0.5,
                       dest_scale="route")
    dest = np.array([[0.0, 2500.0, 3000.0], [0.1, 1000.0, 1500.0]])
    cas.corrected_values(np.empty((0, 5)), np.empty(0, int), 2, dest,
                         np.array([5000.0, 2000.0]))
    np.testing.assert_allclose(net.inputs[-1].numpy()[:, -2:], [[0.5, 0.6], [0.5, 0.75]],
                               rtol=1e-6)
    with pytest.raises(ConfigError, match="sim.casim.dest_scale=route"):
        cas.corrected_values(np.empty((0, 5)), np.empty(0, int), 2, dest)


def test_corrected_cas_factory_honours_threads_and_dest_scale(monkeypatch):
    """`corrected_cas` sets torch's threads from cas.threads and flies
    sim.casim.dest_scale (route: the network sees distance / route length); the table and
    the network are stand-ins, nothing is built."""
    import dac.correction.policy as policy
    import dac.table.vi

    net = InputRecorder()
    monkeypatch.setattr(dac.table.vi, "table_from_config", lambda cfg, progress=False: RhoTable())
    monkeypatch.setattr(policy, "load_or_train",
                        lambda cfg, table, progress=True, allow_train=True: (net, None, True))
    cfg = compose(["sim=airspace", "cas=corrected_closest", "cas.w_c=0.5", "cas.threads=2",
                   "sim.casim.dest_scale=route", "cas.forward=torch"])   # the recorder's forward
    before = torch.get_num_threads()
    try:
        cas = policy.corrected_cas(cfg)
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)
    cas.corrected_values(np.empty((0, 5)), np.empty(0, int), 1, [[0.0, 2500.0, 3000.0]],
                         [5000.0])
    np.testing.assert_allclose(net.inputs[-1].numpy()[0, -2:], [0.5, 0.6], rtol=1e-6)


def test_flown_seed_falls_back_to_the_traffic_seed_without_train_seed():
    """With cas.train_seed deleted (`~cas.train_seed`) the flown network is the one trained
    at the top-level seed."""
    cfg = compose(["experiment=correction_smoke", "cas=corrected_closest", "seed=3",
                   "~cas.train_seed"])
    assert int(flown_train_cfg(cfg).seed) == 3
    assert flown_network_key(cfg) == network_key(compose(["experiment=correction_smoke",
                                                          "seed=3"]))


def test_bad_w_c_string_is_refused_naming_cas_w_c():
    """A cas.w_c string other than `training` is a ConfigError whose message starts with the
    key (what a user greps for)."""
    from dac.core.config import ConfigError
    from dac.correction.policy import flown_w_c

    with pytest.raises(ConfigError, match=r"^cas\.w_c='trained': .*'training'"):
        flown_w_c(compose(["cas=corrected_closest", "cas.w_c=trained"]))


def test_default_networks_keep_their_artifact_names():
    """The trained networks on disk stay found: the default closest network's key hashes
    to 5a18b4e65195094b, correction.target=sum's to 0037c9e731588a0b; the networks of the
    joint chooser at batch 512 every 16 (every network before the default changed, named by
    the pages that fly them: docs/casim/corrected.md) keep 51ec3237cf1b4a4a and
    4a2ee202cb700c1c. A key that added a default field or renamed one would orphan hours of
    training."""
    from dac.core.artifacts import config_hash

    def h(*over):
        return config_hash(network_key(compose(["correction=closest", *over])))

    legacy = ("correction.dqn.chooser=joint", "correction.dqn.batch_size=512",
              "correction.dqn.train_freq=16")
    assert h() == "5a18b4e65195094b"
    assert h("correction.target=sum") == "0037c9e731588a0b"
    assert h(*legacy) == "51ec3237cf1b4a4a"
    assert h(*legacy, "correction.target=sum") == "4a2ee202cb700c1c"
    # the chooser is keyed: the other one at the same batch is another network
    assert h("correction.dqn.chooser=joint") not in ("5a18b4e65195094b", "51ec3237cf1b4a4a")


# -- survivors of the second sampled mutmut run (seed 1; docs/reference/testing.md) ----------------

class NanDelta(nn.Module):
    """A 'network' that answers NaN everywhere and counts its calls."""

    def __init__(self):
        super().__init__()
        self.calls = 0

    def forward(self, obs):
        self.calls += 1
        return torch.full((obs.shape[0], 6), float("nan"))


def test_zero_weight_flies_q_lo_without_evaluating_the_network():
    """cas.w_c = 0 is VICASMulti exactly: q is the hand-worked Q_lo row (-2, -4, -6, -8, -10,
    -1) even with a network that answers NaN, and the network is not evaluated at all (no
    forward pass per step for the uncorrected baseline)."""
    net = NanDelta()
    cas = CorrectedCAS("c", RhoTable(), Encoder("closest", sensing_range=1000.0), net, 0.0)
    states = np.array([[500.0, 1.0, 2.0, 50.0, 50.0]])
    q, sensed = cas.corrected_values(states, np.array([0]), 2,
                                     np.array([[0.1, 4000.0, 4050.0], [0.0, 3000.0, 3000.0]]))
    np.testing.assert_array_equal(q, [[-2.0, -4.0, -6.0, -8.0, -10.0, -1.0], np.zeros(6)])
    assert sensed.tolist() == [True, False]
    assert net.calls == 0


def test_bad_dest_scale_is_refused_naming_its_key():
    """An unknown dest_scale is a ConfigError whose message names sim.casim.dest_scale (the
    key a user sets) and the valid choices."""
    from dac.core.config import ConfigError

    with pytest.raises(ConfigError) as err:
        CorrectedCAS("c", RhoTable(), Encoder("closest", sensing_range=1000.0),
                     KnownDelta(DELTA), 0.5, dest_scale="routes")
    assert str(err.value) == "sim.casim.dest_scale='routes': must be one of fixed, route"


def _clear_sky_obs(n):
    """n aircraft with no intruder at all, flying east to a destination 3 km ahead."""
    from types import SimpleNamespace

    return SimpleNamespace(xy=np.zeros((n, 2)), heading=np.full(n, np.pi / 2),
                           dest=np.tile([3000.0, 0.0], (n, 1)), prev_dist=np.full(n, 3000.0),
                           states=np.empty((0, 5)), own=np.empty(0, dtype=np.int64), n=n)


@pytest.mark.parametrize("over, clear_is_coc", [(["~cas.coc_when_clear"], True),
                                                (["cas.coc_when_clear=false"], False)])
def test_factory_flies_coc_when_clear_by_default(monkeypatch, over, clear_is_coc):
    """`corrected_cas` with cas.coc_when_clear deleted keeps the CAS interface's default (an
    aircraft that senses no intruder gets COC, index 5), and with false flies the corrected
    argmax: MAINTAIN (index 2), where the stand-in network puts its largest correction."""
    import dac.correction.policy as policy
    import dac.table.vi
    from dac.table.mdp import ACTION_NAMES

    monkeypatch.setattr(dac.table.vi, "table_from_config", lambda cfg, progress=False: RhoTable())
    monkeypatch.setattr(policy, "load_or_train",
                        lambda cfg, table, progress=True, allow_train=True:
                        (KnownDelta(DELTA), None, True))
    cas = policy.corrected_cas(compose(["cas=corrected_closest", "cas.w_c=0.5",
                                        "cas.forward=torch", *over]))   # a stand-in net
    want = "COC" if clear_is_coc else "MAINTAIN"
    assert cas.advise(_clear_sky_obs(3)).tolist() == [ACTION_NAMES.index(want)] * 3


def test_trained_network_records_its_key_for_the_training_weight(tmp_path, monkeypatch):
    """A network built by `load_or_train` stores its network key with it, so `cas.w_c:
    training` reads back the correction.w_c it was trained with (0.37 here); the training
    itself is a stand-in (an untrained net), nothing is learned."""
    import pandas as pd

    import dac.correction.dqn as dqn_mod
    from dac.correction.network import CorrectionNet, load_network
    from dac.correction.policy import flown_w_c, load_or_train, stored_training_weight

    def fake_train(cfg, table, **kwargs):
        return dqn_mod.TrainResult(CorrectionNet(hidden=(8,), dueling=False), pd.DataFrame(),
                                   40, 3, 0.1)

    monkeypatch.setattr(dqn_mod, "train", fake_train)
    over = ["experiment=correction_smoke", "correction.w_c=0.37", f"paths.outputs={tmp_path}"]
    cfg = compose(over)
    _, path, cached = load_or_train(cfg, table=RhoTable(), progress=False)
    assert not cached
    _, extra = load_network(path)
    assert extra["key"] == network_key(cfg) and extra["steps"] == 40
    assert stored_training_weight(path) == 0.37
    fly = compose(over + ["cas=corrected_closest", "cas.w_c=training", "cas.train_seed=0",
                          "seed=9"])
    assert flown_w_c(fly, path) == 0.37


def test_networks_live_under_artifacts_correction():
    """The documented artifact location `<paths.artifacts>/correction/<hash>.pt`
    (docs/use/outputs-and-resume.md; the default closest network is
    artifacts/correction/5a18b4e65195094b.pt): a renamed folder would orphan every trained
    network."""
    from pathlib import Path

    cfg = compose(["correction=closest", "paths.artifacts=/data/art"])
    assert network_path(cfg) == Path("/data/art/correction/5a18b4e65195094b.pt")


def test_train_command_names_a_config_that_builds_the_same_network():
    """The command the missing-network error prints composes to the same network key: for a
    plain config the plain command (no experiment=), for an experiment's config that
    experiment."""
    from dac.correction.policy import train_command

    prefix = "python -m dac.train "
    plain = compose(["correction=closest", "mdp=small", "seed=0"])
    assert train_command(plain) == prefix + "correction=closest mdp=small seed=0"
    smoke = compose(["experiment=correction_smoke", "seed=2"])
    cmd = train_command(smoke)
    assert cmd.startswith(prefix + "experiment=correction_smoke ")
    over = cmd[len(prefix):].split()
    assert network_key(compose(over)) == network_key(smoke)
