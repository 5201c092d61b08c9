"""What the ``auv-ftc bench`` commands share: the scenario a command's options name, and the
line on stderr that says what a benchmark does next.
"""

from __future__ import annotations

import argparse
import sys

from auv_ftc_ros.builders.offline import configure
from auv_ftc_ros.builders.scenario import Scenario


def scenario_of(args: argparse.Namespace, duration: float | None = None) -> Scenario:
    """The scenario a bench command's run options name (``duration`` when none is given)."""
    return configure(
        Scenario.load(args.scenario),
        args.controller,
        args.variant,
        args.duration or duration,
        args.overrides,
    )


def stage(text: str) -> None:
    """A line on stderr saying what a benchmark does next (the numbers go to stdout)."""
    print(text, file=sys.stderr, flush=True)
