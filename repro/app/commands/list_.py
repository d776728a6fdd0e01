"""``repro list``: the experiments with one line each."""

from __future__ import annotations

import argparse

HELP = "list all experiments"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """No options."""


def run(args: argparse.Namespace) -> int:
    """Print every experiment with its description; returns 0."""
    from repro import studies

    for name, desc in studies.describe().items():
        print(f"{name:22s} {desc}")
    return 0
