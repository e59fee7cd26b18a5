"""Each range is stated once, in the rule table (dac.core.config.RULES): a module's own checks
keep only what the table cannot express, and the direct entry points (run_experiment, train)
still refuse an out-of-range value, naming the key."""

from __future__ import annotations

import pytest

from dac.core.config import ConfigError, check_values, compose
from dac.sim import validate


@pytest.mark.parametrize("overrides, key", [
    (["sim.speed=0"], "sim.speed"),
    (["rate=-1"], "rate"),
    (["sim=stress", "sim.episodes=0"], "sim.episodes"),
    (["sim=stress", "sim.min_separation=-1"], "sim.min_separation"),
    (["sim=slices", "sim.cells=1"], "sim.cells"),
    (["sim=alerts", "sim.samples=0"], "sim.samples"),
    (["cas=mvp", "cas.pz_margin=0"], "cas.pz_margin"),
    (["cas=mvp", "cas.bounce_deg=181"], "cas.bounce_deg"),
    (["cas=mvp", "cas.resolution_factor=0.5"], "cas.resolution_factor"),
    (["cas=corrected_closest", "cas.w_c=1.5"], "cas.w_c"),
])
def test_an_experiment_refuses_a_value_out_of_the_tables_range(overrides, key):
    with pytest.raises(ConfigError, match=rf"^{key}=.*out of range"):
        validate(compose(overrides))


def test_training_refuses_a_weight_out_of_range_before_it_starts():
    from dac.correction.dqn import train

    cfg = compose(["experiment=correction_smoke", "correction.w_c=2"])
    with pytest.raises(ConfigError, match="^correction.w_c=2"):
        train(cfg, table=None, progress=False)


def test_snap_angle_zero_is_allowed_as_the_steering_code_allows_it():
    check_values(compose(["sim.steering.snap_deg=0"]))
    with pytest.raises(ConfigError, match="sim.steering.snap_deg"):
        check_values(compose(["sim.steering.snap_deg=-1"]))
