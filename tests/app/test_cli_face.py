"""The CLI's top-level options (-v, -q, --log-file) and help without reST markup."""

from __future__ import annotations

import logging

import pytest

from repro.app import commands
from repro.app.cli import _parser, configure_logging, main, plain


def _helps() -> dict[str, str]:
    p = _parser()
    out = {"repro": p.format_help()}
    sub = next(a for a in p._actions if a.dest == "command")
    for name, sp in sub.choices.items():
        out[name] = sp.format_help()
    return out


def test_help_renders_without_rest_markup():
    helps = _helps()
    assert set(helps) == {"repro", *commands.COMMANDS}
    for name, text in helps.items():
        assert "``" not in text and ":func:" not in text and ":mod:" not in text, name
    assert "--log-file" in helps["repro"] and "--verbose" in helps["repro"]


def test_plain_strips_literals_and_roles():
    assert plain("see ``repro list`` and :func:`repro.studies.run`") == \
        "see repro list and repro.studies.run"


def test_log_file_and_verbosity(tmp_path, capsys):
    log = tmp_path / "logs" / "run.log"
    assert main(["-q", "--log-file", str(log), "list"]) == 0
    assert "2d-flexing" in capsys.readouterr().out
    logger = logging.getLogger("repro.test")
    logger.debug("a debug line")
    logger.info("an info line")
    text = log.read_text()
    assert "a debug line" in text and "an info line" in text     # the file gets everything
    err = capsys.readouterr().err
    assert "an info line" not in err                               # -q: warnings only
    configure_logging(verbose=True)
    logger.debug("shown with -v")
    assert "shown with -v" in capsys.readouterr().err
    configure_logging()
    logger.debug("hidden by default")
    logger.info("shown by default")
    err = capsys.readouterr().err
    assert "hidden by default" not in err and "shown by default" in err


def test_verbose_and_quiet_exclude_each_other(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["-v", "-q", "list"])
    assert main(["--log-file", str(tmp_path), "list"]) == 2        # a directory: named error
    assert "is a directory" in capsys.readouterr().err
