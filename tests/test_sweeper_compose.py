"""The skip-done sweeper's shortcut composition (`_sweep_configs`: one Hydra composition per
set of group choices, the value overrides applied to a copy) gives every cell the config that
Hydra's own `load_sweep_config` composes for it, `hydra` node included."""

import pytest
from omegaconf import OmegaConf

from hydra_plugins.dac_sweeper.sweeper import _sweep_configs, sweep_cells

SWEEPS = [
    # the study's sweeps: CAS x seeds x rates
    ["sim=airspace", "cas=vicas_multi,mvp", "seed=0,1", "rate=5,60", "experiment=smoke",
     "sweep_id=t/sweep", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2"],
    # the frontier's knob grids: dotted keys, floats, a nested group's key
    ["sim=airspace", "cas=mvp", "cas.lookahead_s=10.0,20.0", "cas.pz_margin=1.0,1.5",
     "seed=100", "rate=40", "experiment=frontier", "sweep_id=frontier/tune"],
    ["sim=airspace", "cas=vicas_multi", "mdp.reward.w_conflict=15.0,1500.0", "seed=0,1",
     "rate=20", "experiment=frontier", "sweep_id=frontier/grid"],
    # a group choice that differs between cells, and a non-result key
    ["sim=stress", "cas=vicas_closest", "mdp=small,mid3", "seed=3,4", "sim.progress=false",
     "sweep_id=t/stress"],
]


def _composed_by_hydra_and_by_the_shortcut(argv):
    loader, config, cells = sweep_cells(argv)
    calls = []
    full_compose = loader.load_sweep_config

    def counted(master, overrides):
        calls.append(list(overrides))
        return full_compose(master, overrides)

    loader.load_sweep_config = counted
    fast = list(_sweep_configs(loader, config, cells))
    loader.load_sweep_config = full_compose
    full = [full_compose(config, list(cell)) for cell in cells]
    return cells, fast, full, calls


@pytest.mark.parametrize("argv", SWEEPS, ids=["study", "mvp-grid", "vicas-grid", "choices"])
def test_the_shortcut_composes_what_hydra_composes(argv):
    cells, fast, full, calls = _composed_by_hydra_and_by_the_shortcut(argv)
    assert len(cells) == len(fast) == len(full) >= 2
    for cell, (overrides, got), want in zip(cells, fast, full, strict=True):
        assert overrides == list(cell)
        assert OmegaConf.to_container(got) == OmegaConf.to_container(want), cell
        assert got.hydra.job.override_dirname == want.hydra.job.override_dirname
        task = [k for k in want if k != "hydra"]
        assert OmegaConf.to_container(OmegaConf.masked_copy(got, task), resolve=True) == \
            OmegaConf.to_container(OmegaConf.masked_copy(want, task), resolve=True)
        assert got.hydra.sweep.subdir == want.hydra.sweep.subdir
    # the point of it: one composition per set of group choices, not one per cell
    choice_sets = {tuple(o for o in c if o.split("=")[0] in ("sim", "cas", "mdp", "experiment"))
                   for c in cells}
    assert len(calls) == len(choice_sets) < len(cells)


def test_cells_differ_where_their_overrides_do():
    """The copies are independent: each cell keeps its own seed and folder."""
    _, fast, _, _ = _composed_by_hydra_and_by_the_shortcut(SWEEPS[0])
    seeds = [cfg.seed for _, cfg in fast]
    dirs = [cfg.hydra.job.override_dirname for _, cfg in fast]
    assert sorted(set(seeds)) == [0, 1]
    assert len(set(dirs)) == len(fast)
