"""Subcommands of the ``repro`` console script, one module each (a registry as data).

Every module listed in :data:`COMMANDS` defines ``HELP`` (one line), ``add_arguments(p)``
(its :class:`argparse.ArgumentParser` options) and ``run(args) -> int`` (the exit code).
Add a command by writing ``repro/app/commands/<name>.py`` and appending it here.
"""

from __future__ import annotations

import importlib
from types import ModuleType

#: command name -> module (under ``repro.app.commands``), in the order of ``repro --help``.
COMMANDS: dict[str, str] = {
    "list": "list_",
    "run": "run",
    "check": "check",
    "verify": "verify",
    "animate": "animate",
    "solve": "solve",
    "new-scenario": "new_scenario",
    "export": "export",
}


def load(name: str) -> ModuleType:
    """The module of command ``name``."""
    return importlib.import_module(f"repro.app.commands.{COMMANDS[name]}")
