"""The config folders of $DAC_CONFIG_PATH on Hydra's search path, after conf/.

Hydra discovers this plugin in the `hydra_plugins` namespace and asks it for the search path
of every composition: the commands' (`hydra.main`), `dac.core.config.compose` and
`compose_many` (the checks before any job starts) and the skip_done sweeper's. So an option in
`$DAC_CONFIG_PATH/cas/<name>.yaml` is a CAS like those of conf/cas/ (`cas=<name>`, `cas=all`);
conf/ comes first, so a name it already has is not replaced (docs/extend/add-a-cas.md)."""

from __future__ import annotations

from hydra.core.config_search_path import ConfigSearchPath
from hydra.plugins.search_path_plugin import SearchPathPlugin


class DacConfigPath(SearchPathPlugin):
    def manipulate_search_path(self, search_path: ConfigSearchPath) -> None:
        from dac.core.config import config_dirs

        for folder in config_dirs()[1:]:
            search_path.append(provider="dac-config-path", path=f"file://{folder}")
