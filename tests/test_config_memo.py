"""`dac.core.config.memoize_config_files`: each config file's YAML parsed once per process, with
the same compositions as Hydra's own loading, fresh objects per load, and edits picked up."""

import os

from omegaconf import OmegaConf

from dac.core.config import compose, memoize_config_files


def test_memoized_loads_are_fresh_and_follow_edits(tmp_path):
    from hydra._internal.core_plugins.file_config_source import FileConfigSource

    memoize_config_files()
    memoize_config_files()   # idempotent: still the one memoized loader
    assert FileConfigSource.load_config.memoized
    (tmp_path / "a.yaml").write_text("# @package _global_\nx: 1\nnested: {y: [1, 2]}\n")
    source = FileConfigSource(provider="test", path=str(tmp_path))
    first = source.load_config("a.yaml")
    assert OmegaConf.to_container(first.config) == {"x": 1, "nested": {"y": [1, 2]}}
    assert first.header["package"] == "_global_"
    first.config.nested.y.append(3)          # Hydra edits what it loads (it pops defaults)
    first.header["package"] = "changed"
    second = source.load_config("a.yaml")
    assert OmegaConf.to_container(second.config) == {"x": 1, "nested": {"y": [1, 2]}}
    assert second.header["package"] == "_global_"
    # an edited file (another size and mtime) is parsed again
    (tmp_path / "a.yaml").write_text("x: 22\n")
    st = os.stat(tmp_path / "a.yaml")
    os.utime(tmp_path / "a.yaml", ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))
    assert OmegaConf.to_container(source.load_config("a.yaml").config) == {"x": 22}


def test_compositions_equal_hydras_own_file_loading(monkeypatch):
    """The memoized loader composes the same trees as Hydra's original file loader."""
    from hydra._internal.core_plugins import file_config_source as fcs

    memoize_config_files()
    overrides = [[], ["experiment=paper"], ["cas=corrected_sector", "rate=60"],
                 ["experiment=smoke", "cas=mvp"], ["mdp=small", "correction=sector"]]
    memo = [OmegaConf.to_container(compose(o), resolve=False) for o in overrides]
    original = fcs.FileConfigSource.load_config.__wrapped_original__
    monkeypatch.setattr(fcs.FileConfigSource, "load_config", original)
    monkeypatch.setattr("dac.core.config.memoize_config_files", lambda: None)   # stay unmemoized
    plain = [OmegaConf.to_container(compose(o), resolve=False) for o in overrides]
    assert fcs.FileConfigSource.load_config is original
    assert memo == plain
