"""The authors' simulator behaviours (`sim.casim`, off by default) and the authors' angle grid.

Hand-built cases: a three-aircraft step where CASIM's shared sensor drops every alert; the
unwrapped heading error of CASIM's `go_to_dest` near +/-pi worked out step by step; the mid3
grid with pi and pi/2 on its angle nodes, and a 24-node table still mirror-symmetric.
"""

import numpy as np
import pytest

from dac.core.config import compose
from dac.core.geometry import wrap_2pi
from dac.sim.airspace import Airspace, Traffic
from dac.sim.traffic import Kinematics
from dac.table.grid import Grid
from dac.table.mdp import ACTION_NAMES, COC

SR, WR, MAINTAIN, WL, SL = range(5)


class AlertWhenSensing:
    """A stand-in CAS: strong left for every aircraft that senses an intruder, else COC."""

    name = "alert_when_sensing"

    def advise(self, obs):
        return np.where(obs.counts > 0, SL, COC)


def three_aircraft(newest_far: bool) -> Traffic:
    """Two aircraft 600 m apart head-on on y = 0 (each flying at its destination), and one
    5 km from both; `newest_far` puts the far one last in take-off order."""
    conflict_xy = np.array([[0.0, 0.0], [600.0, 0.0]])
    conflict_dest = np.array([[9000.0, 0.0], [-8400.0, 0.0]])
    conflict_heading = np.array([0.0, np.pi])
    far_xy, far_dest, far_heading = [[5000.0, 5000.0]], [[5000.0, 9000.0]], [np.pi / 2]
    if newest_far:
        xy = np.vstack([conflict_xy, far_xy])
        dest = np.vstack([conflict_dest, far_dest])
        heading = np.concatenate([conflict_heading, far_heading])
    else:
        xy = np.vstack([far_xy, conflict_xy])
        dest = np.vstack([far_dest, conflict_dest])
        heading = np.concatenate([far_heading, conflict_heading])
    return Traffic(np.zeros(3, dtype=np.int64), xy, dest, heading)


def airspace_cfg(shared: bool, unwrapped: bool = False):
    cfg = compose(["sim=airspace", "cas=nocas", f"sim.casim.shared_sensor={str(shared).lower()}",
                   f"sim.casim.unwrapped_heading_error={str(unwrapped).lower()}"])
    cfg.sim.n_initial = 0
    return cfg


@pytest.mark.parametrize("shared", [False, True])
def test_shared_sensor_drops_every_alert_when_the_newest_flight_senses_nobody(shared):
    sim = Airspace(airspace_cfg(shared), AlertWhenSensing(), three_aircraft(newest_far=True))
    info = sim.step()
    turn = np.deg2rad(10.0)
    if shared:
        # CASIM: the shared sensor holds the far aircraft's empty list: both fly COC, which
        # keeps a heading already pointing at the destination
        assert (info.alerts, info.dropped) == (0, 2)
        assert np.allclose(sim.heading[:2], [0.0, np.pi])
        assert sim.summary()["alerts_dropped_frac"] == 1.0
        assert sim.summary()["alert_frac"] == 0.0
    else:
        assert (info.alerts, info.dropped) == (2, 0)
        assert np.allclose(sim.heading[:2], [turn, np.pi + turn])
        assert sim.summary()["alerts_dropped_frac"] == 0.0
        assert sim.summary()["alert_frac"] == pytest.approx(2 / 3)
    # the far aircraft flies COC either way
    assert sim.heading[2] == pytest.approx(np.pi / 2)


def test_shared_sensor_keeps_the_alerts_when_the_newest_flight_senses_someone():
    sim = Airspace(airspace_cfg(True), AlertWhenSensing(), three_aircraft(newest_far=False))
    info = sim.step()
    assert (info.alerts, info.dropped) == (2, 0)
    assert sim.summary()["alerts_dropped_frac"] == 0.0


def test_newest_airborne_flight_is_the_last_row():
    # the shared sensor's "newest airborne flight" is the last row only if arrivals are
    # removed in place and take-offs appended (CASIM's deleteat! / push!)
    cfg = compose(["sim=airspace", "cas=nocas", "rate=60", "sim.duration_s=300"])
    sim = Airspace(cfg, AlertWhenSensing())
    for _ in range(300):
        sim.step()
        assert np.all(np.diff(sim.ids) > 0)
        launched = np.flatnonzero(sim.traffic.takeoff_step <= sim.t - 1)
        assert sim.ids[-1] == launched[np.isin(launched, sim.ids)].max()
    assert sum(a.size for a in sim.arrived_ids) > 0   # some left from inside the arrays


# ---------------------------------------------------------------- unwrapped heading error

def kin(unwrapped: bool) -> Kinematics:
    return Kinematics.from_config(airspace_cfg(False, unwrapped), unwrapped_error=unwrapped)


def coc_step(k: Kinematics, heading_deg: float, dest_bearing_deg: float) -> float:
    """Heading (deg in [-180, 180)) after one COC step from the origin."""
    b = np.deg2rad(dest_bearing_deg)
    dest = np.array([[5000.0 * np.cos(b), 5000.0 * np.sin(b)]])
    h = k.new_headings(np.zeros((1, 2)), np.array([wrap_2pi(np.deg2rad(heading_deg))]), dest,
                       np.array([COC]))
    return float((np.rad2deg(h[0]) + 180.0) % 360.0 - 180.0)


def test_wrapped_error_snaps_from_179_onto_minus_179():
    # wrapped error -179 - 179 = -358 = +2 deg, inside the 10 deg snap: point at it
    assert coc_step(kin(False), 179.0, -179.0) == pytest.approx(-179.0)
    assert coc_step(kin(False), -179.0, 179.0) == pytest.approx(179.0)


def test_unwrapped_error_turns_a_step_past_minus_179_then_snaps():
    k = kin(True)
    # |-179 - 179| = 358 >= 10: turn 10 deg to the shorter side (left): 189 = -171 deg
    h = coc_step(k, 179.0, -179.0)
    assert h == pytest.approx(-171.0)
    # then |-179 - (-171)| = 8 < 10: snap
    assert coc_step(k, h, -179.0) == pytest.approx(-179.0)
    # the mirror case turns right: -179 -> -189 = 171 deg
    assert coc_step(k, -179.0, 179.0) == pytest.approx(171.0)


@pytest.mark.parametrize("heading, bearing", [(10.0, 15.0), (179.0, 172.0), (-90.0, -95.0)])
def test_unwrapped_error_is_the_same_away_from_the_seam(heading, bearing):
    assert coc_step(kin(True), heading, bearing) == pytest.approx(coc_step(kin(False), heading,
                                                                           bearing))
    assert coc_step(kin(True), heading, bearing) == pytest.approx(bearing)


def test_airspace_passes_the_flag_to_the_steering():
    for flag in (False, True):
        sim = Airspace(airspace_cfg(False, flag), AlertWhenSensing(), three_aircraft(True))
        assert sim.kin.unwrapped_error is flag


def test_casim_flags_must_be_booleans():
    from dac.core.config import ConfigError
    from dac.sim.airspace import validate

    cfg = airspace_cfg(False)
    cfg.sim.casim.shared_sensor = "yes"
    with pytest.raises(ConfigError, match="sim.casim.shared_sensor"):
        validate(cfg)


# ---------------------------------------------------------------- the authors' angle grid

def test_mid3_angle_axes_have_pi_and_half_pi_on_nodes():
    grid = Grid.from_config(compose().mdp.grid)
    assert grid.shape == (65, 24, 24, 3, 3)
    assert grid.n_states == 336_960
    for axis in grid.axes[1:3]:
        assert axis.spacing == pytest.approx(np.deg2rad(15.0))
        for angle in (np.pi / 2, np.pi, 1.5 * np.pi):
            assert np.min(np.abs(axis.points - angle)) < 1e-12
    # a head-on state sits on one vertex (no interpolation across pi)
    idx, w = grid.interpolants(np.array([[20 * 1800.0 / 64, 0.0, np.pi, 50.0, 50.0]]))
    assert np.count_nonzero(w > 0) == 1


@pytest.fixture(scope="module")
def table24(small_outputs):
    from dac.table.vi import table_from_config

    cfg = compose(["mdp=small", "mdp.grid.theta.n=24", "mdp.grid.psi.n=24",
                   f"paths.outputs={small_outputs}"])
    return table_from_config(cfg, progress=False)


def test_24_node_table_is_mirror_symmetric(table24):
    grid = table24.grid
    assert grid.shape[1:3] == (24, 24)
    q = table24.q.reshape(grid.shape + (6,))
    mirror = (-np.arange(24)) % 24
    qm = q[:, mirror][:, :, mirror]
    for a, b in ((SR, SL), (WR, WL), (MAINTAIN, MAINTAIN), (COC, COC)):
        assert np.allclose(q[..., a], qm[..., b], atol=1e-10)
    # head-on, exactly on a node: its own mirror, so left and right tie
    head_on = table24.q_values(np.array([[600.0, 0.0, np.pi, 50.0, 50.0]]))[0]
    assert head_on[SR] == pytest.approx(head_on[SL], abs=1e-10)
    assert ACTION_NAMES[int(np.argmax(head_on))] != "COC"


# ---------------------------------------------------------------- study modes and the report

def test_paper_study_sweeps_the_airspace_in_both_modes_into_separate_folders():
    from dac.study import stage_commands

    sweeps = stage_commands(["experiment=paper"])["sweep"]
    ours = [c for c in sweeps if "sweep_id=paper/airspace" in c]
    casim = [c for c in sweeps if "sweep_id=paper/airspace_casim" in c]
    assert ours and len(ours) == len(casim)
    flags = {"sim.casim.shared_sensor=true", "sim.casim.unwrapped_heading_error=true"}
    corrected_only = {"sim.casim.dest_scale=route", "cas.w_c=training"}
    for a, b in zip(ours, casim, strict=True):
        assert not any(x.startswith("sim.casim.") for x in a)
        assert flags <= set(b)
        # the corrected CAS alone fly the authors' inputs and weight; the table CAS's cells
        # keep their folders
        corrected = any(x.startswith("cas=corrected_") for x in b)
        assert (corrected_only <= set(b)) == corrected
        assert not corrected_only & set(b) or corrected
        # the same cells, CAS and networks in both modes
        assert [x for x in a if not x.startswith("sweep_id")] == \
            [x for x in b if not x.startswith(("sweep_id", "sim.casim."))
             and x not in corrected_only]
    # the other experiments do not depend on the mode: they run once
    others = [c for c in sweeps if "sim=airspace" not in c]
    assert others and not any("casim" in " ".join(c) for c in others)


def test_paper_casim_preset_turns_both_flags_on_in_its_own_folder():
    from dac.core.config import ConfigError
    from dac.study import stage_commands

    cfg = compose(["experiment=paper_casim"])
    assert cfg.sim.casim.shared_sensor and cfg.sim.casim.unwrapped_heading_error
    assert cfg.study.name == "paper_casim" and list(cfg.study.seeds) == list(range(10))
    assert not compose(["experiment=paper"]).sim.casim.shared_sensor
    sweeps = stage_commands(["experiment=paper_casim"])["sweep"]
    assert sweeps and all("sweep_id=paper_casim/airspace" in c for c in sweeps)
    with pytest.raises(ConfigError, match="study.modes"):
        stage_commands(["study.modes=[default,bogus]"])


def test_report_keeps_the_two_modes_apart():
    import pandas as pd

    from dac.analysis import plotting
    from dac.analysis import summary as analysis

    rows = []
    for flag in (False, True):
        for cas in ("nocas", "vicas_multi"):
            over = f"cas={cas} rate=5 seed=0"
            if flag:
                over += " sim.casim.shared_sensor=true sim.casim.unwrapped_heading_error=true"
            rows.append({"cas": cas, "rate": 5.0, "seed": 0, "casim_shared_sensor": flag,
                         "casim_unwrapped_heading_error": flag, "overrides": over,
                         "nmac_paper": 1.0 + flag, "route_len_norm": 1.1})
    df = analysis.add_labels(pd.DataFrame(rows), verbose=False)
    assert list(df["mode"]) == ["default", "default", "casim", "casim"]
    assert list(df["label"]) == ["No CAS", "VICASMulti", "No CAS [CASIM]", "VICASMulti [CASIM]"]
    summary = analysis.airspace_summary(df, values=("nmac_paper",))
    assert len(summary) == 4 and set(summary["mode"]) == {"default", "casim"}
    colors = plotting.palette(df)
    assert colors["VICASMulti"] == colors["VICASMulti [CASIM]"]
    assert plotting.mode_marker("VICASMulti [CASIM]") != plotting.mode_marker("VICASMulti")
    assert plotting.casim_label("VICASMulti [w_c=0.1]") == "VICASMulti [CASIM w_c=0.1]"
    assert plotting.default_label("VICASMulti [CASIM w_c=0.1]") == "VICASMulti [w_c=0.1]"


def test_results_table_keeps_the_two_modes_apart():
    import pandas as pd

    from dac.analysis import summary as analysis
    from dac.sim import metrics

    rows = []
    for flag in (False, True):
        for cas in ("nocas", "vicas_multi"):
            for seed in (0, 1):
                enc = np.full(6, 1.0)
                enc[0] += 3.0 * flag + (cas == "nocas")
                enc /= enc.sum()   # the rows carry the encounter distribution
                rows.append({"cas": cas, "rate": 5.0, "seed": seed, "casim_shared_sensor": flag,
                             "casim_unwrapped_heading_error": flag, "nmac_paper": 1.0 + 4 * flag,
                             **dict(zip(metrics.ENCOUNTER_BINS, enc, strict=True))})
    df = analysis.add_labels(pd.DataFrame(rows), verbose=False)
    table = analysis.airspace_summary(analysis.drop_repeats(df, "airspace", verbose=False),
                                      values=("nmac_paper", "d_tv"))
    assert len(table) == 4
    multi = table[table["cas"] == "vicas_multi"]
    multi = multi.set_index(multi["mode"].map({"default": False, "casim": True}))
    assert multi.loc[False, "nmac_paper"] == 1.0 and multi.loc[True, "nmac_paper"] == 5.0
    # D_TV against No CAS of the same mode
    want = {flag: metrics.total_variation(
        np.r_[1 + 3 * flag, np.ones(5)] / (6 + 3 * flag), np.r_[2 + 3 * flag, np.ones(5)] /
        (7 + 3 * flag)) for flag in (False, True)}
    for flag in (False, True):
        assert multi.loc[flag, "d_tv"] == pytest.approx(want[flag])
