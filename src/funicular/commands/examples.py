"""``funicular examples``: list the built-in examples, one line each."""

from __future__ import annotations

import argparse

from ..examples import EXAMPLES, parameters

NAME = "examples"
HELP = "list the built-in examples (the paper's structures)"
ORDER = 20


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "-v", "--verbose", action="store_true", help="also list each example's parameters"
    )


def run(args: argparse.Namespace) -> int:
    width = max(len(name) for name in EXAMPLES)
    for name, (_, description, _) in EXAMPLES.items():
        print(f"{name:<{width}}  {description}")
        if args.verbose:
            for param, (default, _) in parameters(name).items():
                print(f"{'':<{width}}    --{param.replace('_', '-')} {default!r}")
    return 0
