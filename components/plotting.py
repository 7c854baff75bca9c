"""Shared plotting set-up for the components' plots (PNG, no display needed)."""

from __future__ import annotations

import importlib
from pathlib import Path
from types import ModuleType
from typing import Any

from components.legs import LEG_POSITIONS


class _Pyplot:
    """matplotlib.pyplot, imported (with the non-interactive Agg backend) on first use: a run, a training or a sweep
    that draws nothing does not pay its second of import time (measured: 1.46 s of `load_system` on 2026-12-17)."""

    _module: ModuleType | None = None

    def __getattr__(self, name: str) -> Any:  # noqa: ANN401 - whatever pyplot holds
        if _Pyplot._module is None:
            importlib.import_module("matplotlib").use("Agg")
            _Pyplot._module = importlib.import_module("matplotlib.pyplot")
        return getattr(_Pyplot._module, name)


plt = _Pyplot()

LEG_LABELS: tuple[str, ...] = tuple(f"{i + 1} {p}" for i, p in enumerate(LEG_POSITIONS))
#: Plots of the end of a run show this much of it.
LAST_WINDOW_S = 6.0


def save(figure: plt.Figure, path: Path) -> Path:
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path
