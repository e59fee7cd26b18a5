"""Shared fixtures: configs composed into a temporary outputs folder, a solved small table."""

from __future__ import annotations

import pytest

from dac.core.config import compose


@pytest.fixture(scope="session")
def small_outputs(tmp_path_factory):
    """One outputs folder for the whole session, so the small table is solved once."""
    return tmp_path_factory.mktemp("outputs")


@pytest.fixture(scope="session")
def small_cfg(small_outputs):
    return compose(["mdp=small", f"paths.outputs={small_outputs}"])


@pytest.fixture(scope="session")
def small_table(small_cfg):
    from dac.table.vi import table_from_config

    return table_from_config(small_cfg, progress=False)
