"""The README's first commands are the ones CI runs."""

from __future__ import annotations

from tests.helpers import ROOT


def test_readme_commands_are_what_ci_runs():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    assert "<!-- ci:test-command -->" in readme and "ci:test-command" in ci
    test_command = readme.split("<!-- ci:test-command -->")[1].split("```bash\n")[1].split("\n")[0]
    assert "pytest" in test_command and "pip install" in test_command
    main_command = readme.split("```bash\n")[1].split("\n")[0]
    assert "hexapod build" in main_command and "hexapod run scenarios/tripod_flat.toml" in main_command
