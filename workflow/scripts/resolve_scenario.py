"""Rule resolve_scenario: the scenario as the workflow uses it, as YAML."""

import sys

sys.path.insert(0, snakemake.scriptdir)  # noqa: F821
from _common import cap_threads, start  # noqa: E402

cap_threads()
log = start(snakemake)  # noqa: F821

import yaml  # noqa: E402

from rvmodel.study.scenario import Scenario  # noqa: E402
from rvmodel.io.tables import atomic_write  # noqa: E402

name = snakemake.wildcards.scenario  # noqa: F821
scenario = Scenario.from_dict(snakemake.params.scenario, name=name)  # noqa: F821  (validates again)
text = f"# Resolved scenario {name!r} (hash {scenario.hash()}); written by the workflow, do not edit.\n"
text += yaml.safe_dump(scenario.to_dict(), sort_keys=False, default_flow_style=False)
atomic_write(snakemake.output[0], lambda sink: sink.write(text), mode="w")  # noqa: F821
log.info("scenario %s, hash %s", name, scenario.hash())
