"""The command line's own rules (hexapod_cli/main.py): --debug anywhere, negative ranges without '=', usage
errors on one line with exit code 1 (issue 19 row 9)."""

from __future__ import annotations

import pytest

from hexapod_cli.main import main, normalise_argv


def test_debug_is_taken_out_wherever_it_is_and_negative_ranges_glued():
    assert normalise_argv(["sweep", "s.toml", "--mu", "-1:2:3", "--phase", "-.5:1:2", "--debug"]) == (
        ["sweep", "s.toml", "--mu=-1:2:3", "--phase=-.5:1:2"], True)
    assert normalise_argv(["sweep", "--mu", "--phase", "1:2:3"]) == (["sweep", "--mu", "--phase", "1:2:3"], False)
    assert normalise_argv(["sweep", "--mu", "-h"]) == (["sweep", "--mu", "-h"], False)     # an option stays one
    assert normalise_argv(["sweep", "--ph", "-180:90:4"]) == (["sweep", "--ph=-180:90:4"], False)   # abbreviated
    assert normalise_argv(["run", "x", "--", "--debug", "--mu", "-1:2:3"]) == (
        ["run", "x", "--", "--debug", "--mu", "-1:2:3"], False)                           # after --: as typed


def test_debug_after_the_command_shows_the_traceback(monkeypatch, capsys):
    from hexapod_cli import component_commands

    monkeypatch.setattr(component_commands, "command_build", lambda args: 1 / 0)
    assert main(["build", "--debug"]) == 1 and "Traceback" in capsys.readouterr().err


def test_a_usage_error_is_one_line_and_exit_code_1(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["no-such-command"])
    err = capsys.readouterr().err
    assert stop.value.code == 1 and "usage: hexapod" in err and len(err.strip().splitlines()) == 1


def test_ctrl_c_before_the_command_starts_is_one_line_and_130(monkeypatch, capsys):
    """Hostile test: Ctrl-C during start-up printed a traceback."""
    from hexapod_cli import main as main_module

    def interrupted() -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(main_module, "parser", interrupted)
    assert main([]) == 130 and capsys.readouterr().err.strip() == "interrupted"
