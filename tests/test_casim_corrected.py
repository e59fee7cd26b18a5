"""The corrected CAS as the authors' airspace flies it (issue 18): destination inputs scaled
by each flight's nominal route length (`sim.casim.dest_scale`), the network's stored training
weight (`cas.w_c=training`) and the training target (`correction.target`).

Independent references: hand-placed flights whose route lengths are known (3 km, 8 km, 5 km),
so the network's destination inputs at take-off are 1.0 or route / 10 km by hand; a network
artifact written with a known stored weight; the TD target of two transitions worked out by
hand for the plain sum Q_lo + delta.
"""

import numpy as np
import pytest
import torch

from dac.cli.checks import validate
from dac.core.config import ConfigError, compose
from dac.correction.dqn import td_loss
from dac.correction.network import CorrectionNet, corrected_q, save_network
from dac.correction.policy import (
    corrected_cas,
    flown_network_key,
    flown_train_cfg,
    flown_w_c,
    network_path,
)
from dac.sim.airspace import Airspace, Traffic


def write_network(cfg, seed: int = 0) -> None:
    """A random network stored as the artifact the corrected CAS of `cfg` flies (its key,
    with the training weight correction.w_c inside it, recorded as training would)."""
    torch.manual_seed(seed)
    net = CorrectionNet()
    path = network_path(flown_train_cfg(cfg))
    path.parent.mkdir(parents=True, exist_ok=True)
    save_network(net, path, {"complete": True, "key": flown_network_key(cfg)})


class Recorder(torch.nn.Module):
    """Wraps a network and keeps every input batch it sees."""

    def __init__(self, net):
        super().__init__()
        self.net, self.inputs = net, []

    def forward(self, x):
        self.inputs.append(x.clone())
        return self.net(x)


# three flights, routes of 3 km and 8 km taking off at step 0 (300 m apart: they sense each
# other), and one of 5 km taking off at step 1
ORIGIN = np.array([[1000.0, 1000.0], [1000.0, 1300.0], [6000.0, 6000.0]])
DEST = ORIGIN + np.array([[3000.0, 0.0], [0.0, 8000.0], [-3000.0, -4000.0]])
ROUTE = np.array([3000.0, 8000.0, 5000.0])


def airspace_cfg(small_outputs, dest_scale: str, *extra):
    # the torch forward: these tests read the inputs the network module is called with
    cfg = compose(["sim=airspace", "mdp=small", "cas=corrected_closest", "cas.w_c=0.5",
                   f"sim.casim.dest_scale={dest_scale}", f"paths.outputs={small_outputs}",
                   "cas.forward=torch", *extra])
    cfg.sim.n_initial = 0
    return cfg


@pytest.mark.parametrize("dest_scale", ["route", "fixed"])
def test_destination_inputs_at_take_off(small_outputs, small_table, dest_scale):
    """Under `route` a flight's distance and previous distance inputs are 1.0 at take-off
    (CASIM normalize_obs!); under `fixed` they are its straight distance / 10 km."""
    cfg = airspace_cfg(small_outputs, dest_scale)
    write_network(cfg)
    cas = corrected_cas(cfg)
    cas.net = Recorder(cas.net)
    heading = np.arctan2(*(DEST - ORIGIN).T[::-1])
    traffic = Traffic(np.array([0, 0, 1]), ORIGIN, DEST, heading)
    sim = Airspace(cfg, cas, traffic)
    sim.step()
    xy = sim.xy.copy()
    sim.step()
    first, second = (x.numpy().astype(float) for x in cas.net.inputs)
    expected = np.ones(3) if dest_scale == "route" else ROUTE / 10000.0
    # step 0: the two flights that took off; step 1: the new one is the last row
    np.testing.assert_allclose(first[:, -2:], np.repeat(expected[:2, None], 2, 1), rtol=1e-6)
    np.testing.assert_allclose(second[-1, -2:], [expected[2]] * 2, rtol=1e-6)
    # a step later the first two have moved: the distance input is the new distance over
    # the same scale, the previous one the take-off distance
    scale = ROUTE[:2] if dest_scale == "route" else np.full(2, 10000.0)
    np.testing.assert_allclose(second[:2, -2], np.hypot(*(DEST[:2] - xy[:2]).T) / scale,
                               rtol=1e-6)
    np.testing.assert_allclose(second[:2, -1], ROUTE[:2] / scale, rtol=1e-6)


def test_route_scale_needs_the_airspace_route_lengths(small_outputs, small_table):
    from types import SimpleNamespace

    cfg = airspace_cfg(small_outputs, "route")
    write_network(cfg)
    cas = corrected_cas(cfg)
    obs = SimpleNamespace(states=np.empty((0, 5)), own=np.empty(0, int), n=1,
                          xy=np.zeros((1, 2)), heading=np.zeros(1), dest=np.ones((1, 2)),
                          prev_dist=np.ones(1))
    with pytest.raises(ConfigError, match="sim.casim.dest_scale"):
        cas.advise(obs)
    with pytest.raises(ConfigError, match="sim.casim.dest_scale.*fixed, route"):
        validate(compose(["sim=airspace", "sim.casim.dest_scale=nominal"]))


def test_w_c_training_flies_the_stored_weight(small_outputs, small_table):
    """cas.w_c=training flies the weight recorded with the network (0.3 here, neither the
    config's cas.w_c default 0.05 nor the training default 0.25), and the parquet's w_c
    column says so."""
    cfg = airspace_cfg(small_outputs, "fixed", "cas.w_c=training", "correction.w_c=0.3")
    validate(cfg)
    write_network(cfg)
    assert corrected_cas(cfg).w_c == pytest.approx(0.3)
    assert flown_w_c(cfg) == pytest.approx(0.3)
    # the same network at an explicit weight flies that weight
    explicit = airspace_cfg(small_outputs, "fixed", "cas.w_c=0.05", "correction.w_c=0.3")
    assert corrected_cas(explicit).w_c == pytest.approx(0.05)
    with pytest.raises(ConfigError, match="cas.w_c.*'training'"):
        validate(airspace_cfg(small_outputs, "fixed", "cas.w_c=trained"))


def test_target_sum_is_keyed_apart_and_the_default_key_is_unchanged(small_outputs):
    from omegaconf import OmegaConf

    cfg = compose(["correction=closest", f"paths.outputs={small_outputs}"])
    before = compose(["correction=closest", f"paths.outputs={small_outputs}"])
    OmegaConf.set_struct(before, False)
    del before.correction["target"]          # the config as it was before the option
    assert network_path(cfg) == network_path(before)
    summed = compose(["correction=closest", "correction.target=sum",
                      f"paths.outputs={small_outputs}"])
    assert network_path(summed) != network_path(cfg)
    with pytest.raises(ConfigError, match="correction.target"):
        from dac.correction.dqn import train

        bad = compose(["experiment=correction_smoke", "correction.target=weigthed",
                       f"paths.outputs={small_outputs}"])
        train(bad, None, progress=False)


from test_correction import _Lookup  # noqa: E402  (a 'network' of exact rows, by state id)


@pytest.mark.parametrize("double_q", [True, False])
def test_sum_target_by_hand(double_q):
    """target=sum: Qc = Q_lo + delta, whatever w_c. Transition 0: Q(s, 2) = -0.6 + 0.4;
    online Qc(s') = [-0.1, 1.3, -0.2, -0.4, -0.5, -0.05] picks a* = 1, where the target's
    Qc(s') = [-0.1, -0.1, -0.2, -0.4, -0.5, 0.75] is -0.1 (its own max: 0.75). Transition 1
    is terminal: y = -0.25, Q(s, 5) = -0.1 + 0.2."""
    obs, next_obs = torch.zeros(2, 23), torch.zeros(2, 23)
    obs[:, 0] = torch.tensor([0.0, 1.0])
    next_obs[:, 0] = torch.tensor([2.0, 3.0])
    batch = {"obs": obs, "next_obs": next_obs,
             "q_lo": torch.tensor([[-0.2, -0.2, -0.6, -0.2, -0.2, -0.2],
                                   [0.0, 0.0, 0.0, 0.0, 0.0, -0.1]]),
             "next_q_lo": torch.tensor([[-0.1, -0.3, -0.2, -0.4, -0.5, -0.05],
                                        [-0.1] * 6]),
             "action": torch.tensor([2, 5]), "reward": torch.tensor([0.5, -0.25]),
             "terminated": torch.tensor([0.0, 1.0]), "weight": torch.ones(2)}
    online = _Lookup([[0, 0, 0.4, 0, 0, 0], [0, 0, 0, 0, 0, 0.2], [0, 1.6, 0, 0, 0, 0],
                      [1, 0, 0, 0, 0, 0]])
    target = _Lookup([[0] * 6, [0] * 6, [0, 0.2, 0, 0, 0, 0.8], [0.5, 0, 0, 0, 0, 0]])
    _, td, q_sa = td_loss(batch, online, target, 0.25, 0.95, double_q, 1.0, "sum")
    y = np.array([0.5 + 0.95 * (-0.1 if double_q else 0.75), -0.25])
    q = np.array([-0.2, 0.1])
    np.testing.assert_allclose(q_sa.numpy(), q, atol=1e-6)
    np.testing.assert_allclose(td.numpy(), y - q, atol=1e-6)
    x = torch.zeros(1, 23)
    lo = torch.tensor([[0.1, 0.2, 0.3, 0.4, 0.5, 0.6]])
    torch.testing.assert_close(corrected_q(online, x, lo, 0.9, "sum"), lo + online(x))


def test_study_flies_the_selected_weight_in_our_mode_and_the_training_weight_in_casim():
    """The held-out choice reaches our mode's corrected sweeps only; the CASIM mode's fly
    cas.w_c=training (one cas.w_c override each), and paper_casim runs no selection."""
    from dac.study import stage_commands

    sweep = stage_commands(["experiment=paper"], {"corrected_closest": 0.02,
                                                  "corrected_sector": 0.05})["sweep"]
    corrected = [c for c in sweep if "sim=airspace" in c and any("corrected_" in x for x in c)]
    for c in corrected:
        wcs = [x for x in c if x.startswith("cas.w_c=")]
        casim = "sweep_id=paper/airspace_casim" in c
        assert wcs == (["cas.w_c=training"] if casim else
                       ["cas.w_c=0.02" if "cas=corrected_closest" in c else "cas.w_c=0.05"])
    assert stage_commands(["experiment=paper_casim"])["select_wc"] == []
    assert stage_commands(["experiment=paper"])["select_wc"]
