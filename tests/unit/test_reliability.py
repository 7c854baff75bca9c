"""The command line's last line of defence: an unexpected exception is one line; a missing extra is named."""

from __future__ import annotations


def test_an_unexpected_exception_is_one_line_and_please_report(monkeypatch, capsys):
    from hexapod_cli import component_commands
    from hexapod_cli.main import main

    def broken(args: object) -> int:
        raise ZeroDivisionError("boom")

    monkeypatch.setattr(component_commands, "command_build", broken)
    assert main(["build"]) == 1
    err = capsys.readouterr().err
    assert "internal error: ZeroDivisionError: boom" in err and "please report" in err and "Traceback" not in err
    assert main(["--debug", "build"]) == 1
    assert "Traceback" in capsys.readouterr().err


def test_bench_without_its_extra_names_the_extra(monkeypatch, capsys):
    import importlib.util

    from hexapod_cli.main import main

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "mujoco" else real(name, *a))
    assert main(["bench"]) == 1
    assert 'pip install -e ".[bench]"' in capsys.readouterr().err
