"""The layers as Python loads them: every module of a layer imported in a fresh interpreter loads nothing of the
layers above it (tests/unit/test_architecture.py checks the same on the import graph's text)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from tests.helpers import ROOT

#: layer -> the packages above it, none of which importing the layer may load
ABOVE = {"components": ("cosim", "learning", "bench", "hexapod_cli"),
         "cosim": ("learning", "bench", "hexapod_cli"),
         "learning": ("bench", "hexapod_cli")}


@pytest.mark.parametrize("layer", list(ABOVE))
def test_a_layer_loads_nothing_of_the_layers_above(layer):
    above = ABOVE[layer]
    code = (f"import importlib, pkgutil, sys, {layer}\n"
            f"names = [m.name for m in pkgutil.walk_packages({layer}.__path__, '{layer}.')]\n"
            "for name in names: importlib.import_module(name)\n"
            f"print(len(names)); print(sorted(m for m in sys.modules if m.split('.')[0] in {above!r}))\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert result.returncode == 0, result.stderr
    count, loaded = result.stdout.strip().splitlines()[-2:]
    assert int(count) >= 10 and loaded == "[]", result.stdout
