"""Cross-module validation of a composed config: the layer above the modules it checks.

`validate(cfg, reference)` runs the rule table (`dac.core.config.check_values`: type and range of
every number) and then each module's own cross-key checks (`VALIDATORS`: the grid and model,
the airborne-count memory guard, the simulator, the CAS); `check_jobs(jobs)` does it
for every cell of a command line and `check_overrides(overrides)` for an override list.
`dac.cli.entry` calls these before any job starts; the ground layer (`dac.core.config`) imports no
dac module, so the checks that need the modules live here.
"""

from __future__ import annotations

from omegaconf.errors import OmegaConfBaseException

from dac.core.config import ConfigError, cells, check_values, compose_many, require
from dac.sim import validate as validate_sim
from dac.sim.airspace import expected_airborne
from dac.table.grid import Grid
from dac.table.mdp import PairwiseModel
from dac.table.vi import check_q_dtype


def _check_mdp(cfg) -> None:
    grid = Grid.from_config(cfg.mdp.grid)
    PairwiseModel.from_config(cfg.mdp, grid.rho_max)


def _check_sim(cfg) -> None:
    validate_sim(cfg)


def _check_cas(cfg) -> None:
    cas = cfg.cas
    if "q_dtype" in cas:
        check_q_dtype(str(cas.q_dtype))
    if "encoding" in cas and "correction" in cfg:
        require(str(cas.encoding) == str(cfg.correction.encoding), "correction",
                f"cas={cas.name} flies the {cas.encoding} encoding; drop the correction= "
                f"override (cas={cas.name} selects correction={cas.encoding})",
                str(cfg.correction.name))
    if "correction" in cfg:
        _check_network(cfg)


def _check_network(cfg) -> None:
    """The correction network against its encoding and forward, before anything is trained
    (the same checks as `dac.correction.network.build_network` and `CorrectedCAS`)."""
    corr = cfg.correction
    network = str(corr.dqn.get("network", "mlp"))
    require(network in ("mlp", "attention"), "correction.dqn.network",
            "must be one of mlp, attention", network)
    if network == "attention":
        require(str(corr.encoding) == "attention", "correction.dqn.network",
                f"attention needs correction.encoding=attention (its input carries the presence "
                f"flags); the {corr.encoding} encoding takes: mlp", network)
        forward = str(cfg.cas.get("forward", "torch"))
        require("encoding" not in cfg.cas or forward == "torch", "cas.forward",
                "the compiled forward (numba) is the MLP's; the attention network "
                "(correction.dqn.network=attention) flies: torch", forward)


def _check_airborne(cfg) -> None:
    """Memory guard: refuse an airspace run whose expected airborne count exceeds
    `sim.max_airborne` (each aircraft costs state, and pairs grow with its square)."""
    sim = cfg.sim
    if str(sim.name) != "airspace" or "max_airborne" not in sim:
        return
    n = expected_airborne(cfg)
    if n > sim.max_airborne:
        per_rate = (n - float(sim.n_initial)) / float(cfg.rate)
        rate_max = (float(sim.max_airborne) - float(sim.n_initial)) / per_rate
        raise ConfigError(
            f"rate={cfg.rate!r}: expected {n:.3g} aircraft airborne, more than "
            f"sim.max_airborne={sim.max_airborne}; allowed with these sim settings: "
            f"0 < rate <= {rate_max:.4g} (or raise sim.max_airborne)")


# every cross-key check run on each composed cell, in this order (extend by appending)
VALIDATORS: list = [_check_mdp, _check_airborne, _check_sim, _check_cas]


def validate(cfg, reference=None) -> None:
    """Every check of a composed config (numbers first, then the modules' own checks);
    raises ConfigError naming the first bad key."""
    check_values(cfg, reference)
    for check in VALIDATORS:
        try:
            check(cfg)
        except ConfigError:
            raise
        except (TypeError, ValueError, KeyError, AttributeError,
                OmegaConfBaseException) as err:  # a value of the wrong kind, a missing key
            text = " ".join(str(err).split())[:300]
            raise ConfigError(f"{check.__name__[7:]}: invalid config ({text})") from None


def check_jobs(jobs: list[list[str]]) -> None:
    """Compose and validate every job; ConfigError naming the job (of several) and the key."""
    for i, (cell, cfg, reference) in enumerate(compose_many(jobs)):
        try:
            validate(cfg, reference)
        except ConfigError as err:
            where = f" (job #{i}: {' '.join(cell)})" if len(jobs) > 1 else ""
            raise ConfigError(f"{err}{where}") from None


def check_overrides(overrides: list[str], multirun: bool = True) -> None:
    """Validate a command line's overrides (every cell of a sweep) without running anything."""
    check_jobs(cells([o for o in overrides if not o.lstrip("+~").startswith("hydra")],
                     multirun))
