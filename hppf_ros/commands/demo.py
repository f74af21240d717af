"""``hppf demo``: fit the default walking clip into the body model and print the error.

A thin wrapper over ``hppf fit-mocap --clip cmu_07_01_walk``; later stages of the project
grow it into the full synthetic-sequence-to-tracking demonstration.
"""

from __future__ import annotations

import argparse
from typing import Any

DEFAULT_CLIP = "cmu_07_01_walk"


def register(subparsers: Any) -> None:
    """Add the ``demo`` subcommand."""
    p = subparsers.add_parser("demo", help=f"fit {DEFAULT_CLIP} into the body model",
                              description=__doc__)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the fit on the default clip at 20 fps and print the per-joint table."""
    from hppf_ros.commands.fit import error_table, fit_clip

    print(error_table(fit_clip(DEFAULT_CLIP, 20.0)))
    return 0
