"""The layout's contracts: imports run one way, a component is a folder plus a registry entry, the FMI
importer checks what it needs, FMUs ship sources an importer can rebuild."""

from __future__ import annotations

import subprocess
import sys

from tests.unit.test_architecture import ROOT


def test_components_import_nothing_of_cosim():
    """Every module under components/ imported in a fresh interpreter loads no cosim module."""
    code = ("import importlib, pkgutil, sys, components\n"
            "names = [m.name for m in pkgutil.walk_packages(components.__path__, 'components.')]\n"
            "for name in names: importlib.import_module(name)\n"
            "print(len(names)); print(sorted(m for m in sys.modules if m == 'cosim' or m.startswith('cosim.')))\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert result.returncode == 0, result.stderr
    count, loaded = result.stdout.strip().splitlines()
    assert int(count) >= 25 and loaded == "[]", result.stdout
