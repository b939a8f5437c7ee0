"""`--config FILE` and `--config-text '{...}'`: the PipelineConfig options that `run`, `demo`,
`solve` and `experiment` share (drake_place.pipeline.config)."""

from __future__ import annotations

import argparse
from pathlib import Path


def AddConfigArguments(parser: argparse.ArgumentParser) -> None:
    """Adds --config and --config-text to `parser`."""
    parser.add_argument(
        "--config",
        type=Path,
        default=None,
        metavar="FILE",
        help="a PipelineConfig YAML (solver, top_k, seed, verification, motion, scorer, ...)",
    )
    parser.add_argument(
        "--config-text",
        default="{}",
        metavar="YAML",
        help="inline PipelineConfig YAML applied after --config; the flags come last",
    )


def ConfigFromArguments(args: argparse.Namespace, defaults=None, **flags):
    """The PipelineConfig of a command: `defaults` (the command's own), then --config, then
    --config-text, then the `flags` that were given (not None)."""
    from drake_place.pipeline.config import ConfigWithFlags, LoadPipelineConfig

    config = LoadPipelineConfig(args.config, args.config_text, defaults)
    return ConfigWithFlags(config, **flags)
