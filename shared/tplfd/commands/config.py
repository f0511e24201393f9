"""Print the teach configuration in effect, as a TOML file to start one's own from.

X
    tplfd config --config my.toml --set gmm.fusion=gaussian
    tplfd teach demos/glue --model glue.model.json --config my.toml

The tables are those ``--config`` reads ([teach], [vision], [gmm], [grouping], [relevance],
[cut_in]); what each field means is in the docstring of its config class (TeachConfig in
tplfd.teach_config, VisionConfig in tplfd.vision.config, the others in tplfd.learn.config).
"""

from __future__ import annotations

import argparse

from tplfd.commands.teach import add_config_arguments, teach_config

STAGES = ("vision", "gmm", "grouping", "relevance", "cut_in")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_config_arguments(parser)


def run(args: argparse.Namespace) -> int:
    from tplfd.config import to_toml

    config = teach_config(args).to_dict()
    tables = {"teach": {k: v for k, v in config.items() if k not in STAGES}}
    tables.update({stage: config[stage] for stage in STAGES})
    print(to_toml(tables), end="")
    return 0
