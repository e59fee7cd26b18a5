"""The corrected CAS's compiled path (`dac.correction.kernels`, backend=numba) against its
numpy reference (issue 35).

Independent references: the numpy encoding `Encoder.encode` + `slot_q_lo` / `all_q_lo` over
the table's own lookups (the path the compiled one replaces), the torch network's forward,
and a whole airspace flown by the reference path (k-d tree pairs, `observe`, the numpy
encoding) step by step beside the compiled step. The compiled step with the torch forward
must fly the reference's airspace bit for bit (so the default's result keys stay); the
compiled forward (`cas.forward=numba`) must give torch's advisories wherever the two best
corrected values are more than a small epsilon apart, and is keyed apart.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from dac.analysis.results import result_keys
from dac.cas.encoding import Encoder, slot_q_lo
from dac.core.config import compose
from dac.correction.kernels import encode_q_lo, mlp_forward
from dac.correction.network import CorrectionNet, save_network
from dac.correction.policy import (
    CorrectedCAS,
    all_q_lo,
    corrected_cas,
    flown_network_key,
    flown_train_cfg,
    network_path,
)
from dac.sim.airspace import Airspace

SENSING = 1000.0


def write_network(cfg, seed: int = 0) -> None:
    """A random network stored as the artifact the corrected CAS of `cfg` flies."""
    torch.manual_seed(seed)
    net = CorrectionNet()
    path = network_path(flown_train_cfg(cfg))
    path.parent.mkdir(parents=True, exist_ok=True)
    save_network(net, path, {"complete": True, "key": flown_network_key(cfg)})


def airspace_cfg(outputs, cas="corrected_closest", *extra):
    return compose(["sim=airspace", "mdp=small", f"cas={cas}", "cas.w_c=0.5", "rate=60",
                    "sim.duration_s=300", "sim.progress=false", f"paths.outputs={outputs}",
                    *extra])


def random_pairs(rng, n_own, m):
    """m pairwise states of n_own ownships (owners in random order): ranges up to past the
    sensing range and the table's edge, angles anywhere in [0, 2pi) (some on the sector
    boundaries), the table's speed."""
    states = np.column_stack([
        rng.uniform(1.0, 1.3 * SENSING, m), rng.uniform(0.0, 2 * np.pi, m),
        rng.uniform(0.0, 2 * np.pi, m), np.full(m, 50.0), np.full(m, 50.0)])
    states[: m // 10, 1] = rng.choice([0.0, np.pi / 2, np.pi, 3 * np.pi / 2], m // 10)
    owner = rng.integers(0, n_own, m)
    return states, owner


@pytest.mark.parametrize("scheme", ["closest", "sector"])
@pytest.mark.parametrize("all_q", [False, True])
def test_encoding_and_q_lo_are_the_numpy_reference_bit_for_bit(small_table, scheme, all_q):
    rng = np.random.default_rng(3)
    enc = Encoder(scheme, sensing_range=SENSING)
    cas = CorrectedCAS("c", small_table, enc, CorrectionNet(), 0.5, backend="numba",
                       q_lo="all" if all_q else "slots")
    assert cas.backend == "numba"
    for n_own, m in [(1, 0), (7, 3), (40, 300), (200, 1500)]:
        states, owner = random_pairs(rng, n_own, m)
        dest = np.column_stack([rng.uniform(-np.pi, np.pi, n_own),
                                rng.uniform(0, 1.5e4, n_own), rng.uniform(0, 1.5e4, n_own)])
        x_ref, slots, present = enc.encode(states, owner, n_own, dest)
        q_ref = (all_q_lo(small_table, states, owner, n_own, SENSING) if all_q
                 else slot_q_lo(small_table, slots, present))
        order = np.argsort(owner, kind="stable")
        starts = np.searchsorted(owner[order], np.arange(n_own + 1))
        x, q_lo, sensed = encode_q_lo(states[order], starts, dest, np.full(n_own, 1e4),
                                      SENSING, scheme == "closest", all_q, cas._scale,
                                      *cas._table_args(states))
        assert x.dtype == np.float32
        np.testing.assert_array_equal(x, x_ref)
        np.testing.assert_array_equal(q_lo, q_ref)
        np.testing.assert_array_equal(sensed, present.any(axis=1))


class Recorder(torch.nn.Module):
    """Wraps a network and keeps every input batch it sees."""

    def __init__(self, net):
        super().__init__()
        self.net, self.inputs = net, []

    def forward(self, x):
        self.inputs.append(x.clone())
        return self.net(x)


def fly_both(cfg, fast, ref, steps):
    """Fly the compiled and the reference CAS on the same traffic; return the step the
    states or the network inputs first differ at (None: never), whether the compiled step
    ran at each step, and both airspaces."""
    fast.net, ref.net = Recorder(fast.net), Recorder(ref.net)
    calls = []
    step = fast.airspace_step

    def counted(*args, **kw):
        out = step(*args, **kw)
        calls.append(out is not None)
        return out

    fast.airspace_step = counted
    a, b = Airspace(cfg, fast), Airspace(cfg, ref)
    for t in range(steps):
        a.step()
        b.step()
        x_a, x_b = fast.net.inputs, ref.net.inputs
        if not (np.array_equal(a.ids, b.ids) and np.array_equal(a.xy, b.xy)
                and np.array_equal(a.heading, b.heading) and len(x_a) == len(x_b)
                and (not x_a or torch.equal(x_a[-1], x_b[-1]))):
            return t, calls, a, b
    return None, calls, a, b


@pytest.mark.parametrize("cas, extra", [
    ("corrected_closest", []),
    ("corrected_sector", []),
    ("corrected_closest", ["cas.q_lo=all", "sim.casim.dest_scale=route",
                           "sim.casim.shared_sensor=true"]),
])
def test_compiled_airspace_step_flies_the_reference_bit_for_bit(small_outputs, small_table,
                                                                  cas, extra):
    cfg = airspace_cfg(small_outputs, cas, "cas.forward=torch", *extra)
    write_network(cfg)
    fast = corrected_cas(cfg)
    assert fast.backend == "numba" and fast.forward == "torch"
    ref = copy.copy(fast)
    ref.backend = "numpy"          # the numpy encoding over the same table and network
    ref.reset()
    diverged, calls, a, b = fly_both(cfg, fast, ref, 300)
    assert diverged is None, f"diverged at step {diverged}"
    assert calls and all(calls)     # the compiled step ran at every step
    assert a.summary() == pytest.approx(b.summary(), nan_ok=True, rel=0, abs=0)
    assert a.aircraft_steps > 20000 and a.alert_steps > 0   # dense, with advisories


def test_a_reused_cas_tracks_a_new_run_as_a_fresh_one(small_outputs, small_table):
    """The previous distances are tracked by id: a new run flown by the same CAS object
    (ids start again at 0, the flights at their origins) flies as with a fresh CAS."""
    cfg = airspace_cfg(small_outputs)
    write_network(cfg)
    used = corrected_cas(cfg)
    first = Airspace(cfg, used)
    for _ in range(150):
        first.step()
    fresh = corrected_cas(cfg)
    diverged, _, _, _ = fly_both(cfg, used, fresh, 150)
    assert diverged is None


def test_compiled_forward_matches_torch_within_float32_rounding():
    torch.manual_seed(1)
    rng = np.random.default_rng(1)
    for dueling in (True, False):
        net = CorrectionNet(dueling=dueling).eval()
        x = rng.normal(size=(500, 23)).astype(np.float32)
        with torch.no_grad():
            want = net(torch.as_tensor(x)).numpy()
        got = mlp_forward(x, *net.export_arrays())
        np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-6)


def test_compiled_forward_gives_torch_advisories_away_from_ties(small_outputs, small_table):
    """In a dense airspace flown by the reference, both forwards advise every aircraft
    from the same observations: identical advisories wherever torch's two best corrected
    values are more than EPS apart."""
    eps = 1e-6
    cfg = airspace_cfg(small_outputs)
    write_network(cfg)
    ref = corrected_cas(cfg)
    ref.backend = "numpy"
    nn_cas = copy.copy(ref)
    nn_cas.forward, nn_cas._weights = "numba", ref.net.export_arrays()
    nn_cas.backend = "numba"
    seen = {"checked": 0, "ties": 0}

    def advise(obs):
        adv = CorrectedCAS.advise(ref, obs)
        from dac.cas.encoding import destination_features

        dest = destination_features(obs.xy, obs.heading, obs.dest, obs.prev_dist)
        q, sensed = ref.corrected_values(obs.states, obs.own, obs.n, dest)
        top = np.sort(q, axis=1)
        clear = (top[:, -1] - top[:, -2] > eps) | ~sensed
        other = nn_cas.advise(obs)
        np.testing.assert_array_equal(other[clear], adv[clear])
        seen["checked"] += int(clear.sum())
        seen["ties"] += int((~clear).sum())
        return adv

    ref.advise = advise
    sim = Airspace(cfg, ref)
    for _ in range(200):
        sim.step()
    assert seen["checked"] > 10000
    assert seen["ties"] < seen["checked"] // 100


def test_the_torch_forward_keeps_the_earlier_result_key_and_the_compiled_one_is_apart(
        small_outputs):
    """The default (compiled) forward is keyed apart; `cas.forward=torch` has the result key
    of a config without the key (every corrected result flown before it existed)."""
    from omegaconf import OmegaConf, open_dict

    fwd = airspace_cfg(small_outputs)
    assert fwd.cas.forward == "numba"
    torch_cfg = airspace_cfg(small_outputs, "corrected_closest", "cas.forward=torch")
    earlier = OmegaConf.create(OmegaConf.to_container(torch_cfg))
    with open_dict(earlier):
        del earlier.cas["forward"]
    assert result_keys(torch_cfg)["result_key"] == result_keys(earlier)["result_key"]
    assert result_keys(fwd)["result_key"] != result_keys(torch_cfg)["result_key"]
    assert result_keys(fwd)["network_key"] == result_keys(torch_cfg)["network_key"]
