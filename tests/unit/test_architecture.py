"""The layout's contracts: imports run one way, a component is a folder plus a registry entry, the FMI
importer checks what it needs, FMUs ship sources an importer can rebuild."""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import pytest

from tests.helpers import ROOT


def test_cosim_names_no_component():
    """The master layer has no component name, URDF or robot topic literal: the registry says them."""
    pattern = re.compile(r"""["'](robot|cpg|hexapod\.urdf|/tf|/robot_description|terrain)["']""")
    offenders = [f"{path.name}:{n}: {line.strip()}" for path in sorted((ROOT / "cosim").glob("*.py"))
                 for n, line in enumerate(path.read_text().splitlines(), 1) if pattern.search(line)]
    assert offenders == []


@pytest.mark.parametrize("name", ["cpg", "robot", "supervisor", "leg_mapping"])
def test_component_readme_variable_table_is_current(name: str):
    from components.fmi3.model_description import variable_table_markdown

    variables = importlib.import_module(f"components.{name}.fmu").variables
    assert variable_table_markdown(variables()) in (ROOT / "components" / name / "README.md").read_text()


# ---------------------------------------------------------------------------- the import graph

#: The project's packages, lowest layer first; a module may import its own layer and those before it.
LAYERS = (("components",), ("cosim",), ("learning",), ("bench",), ("hexapod_cli",))


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph() -> dict[str, set[str]]:
    """Module -> the project's modules it imports anywhere in its text (function-level imports included)."""
    import ast

    modules = {_module_name(path): path for layer in LAYERS for package in layer
               for path in sorted((ROOT / package).rglob("*.py"))}

    def known(name: str) -> str | None:
        while name and name not in modules:
            name = name.rpartition(".")[0]
        return name or None

    graph: dict[str, set[str]] = {}
    for module, path in modules.items():
        targets: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                targets.update(filter(None, (known(alias.name) for alias in node.names)))
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    package = module.split(".")[: len(module.split(".")) - node.level + (path.name == "__init__.py")]
                    base = ".".join([*package, *([node.module] if node.module else [])])
                targets.update(filter(None, (known(f"{base}.{alias.name}") or known(base) for alias in node.names)))
        graph[module] = targets - {module}
    return graph


def _layer(module: str) -> int:
    return next(i for i, layer in enumerate(LAYERS) if module.split(".")[0] in layer)


def test_imports_run_one_way():
    """components <- cosim <- learning <- bench <- hexapod_cli: nothing imports a layer above its own."""
    graph = import_graph()
    upward = sorted(f"{m} -> {t}" for m, targets in graph.items() for t in targets if _layer(t) > _layer(m))
    assert len(graph) > 80 and upward == []


def test_no_component_imports_another():
    """A component's folder imports the shared plumbing only (errors, fmi3, hooks, legs, ...), never a sibling:
    the robot's checks are handed the CPG's FMU, they do not build it."""
    graph = import_graph()
    folders = {p.name for p in (ROOT / "components").iterdir() if (p / "fmu.py").is_file()}

    def component(module: str) -> str | None:
        parts = module.split(".")
        return parts[1] if parts[0] == "components" and len(parts) > 2 and parts[1] in folders else None

    crossing = sorted(f"{m} -> {t}" for m, targets in graph.items() for t in targets
                      if component(m) and component(t) and component(m) != component(t))
    assert folders >= {"cpg", "robot", "supervisor", "leg_mapping"} and crossing == []


def test_the_import_graph_has_no_cycle():
    """Tarjan's strongly connected components over every module: none has more than one member."""
    graph = import_graph()
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    cycles: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            members = []
            while (w := stack.pop()) != v:
                members.append(w)
            if members:
                cycles.append(sorted([v, *members]))

    for module in sorted(graph):
        if module not in index:
            visit(module)
    assert cycles == []


def test_the_graph_sees_function_level_imports():
    """The checks above would pass on a blind graph: it must see an import inside a function (as the CLI's are)."""
    graph = import_graph()
    assert "learning.train" in graph["hexapod_cli.learning_commands"]      # imported inside command_train
    assert "cosim.run" in graph["hexapod_cli.run_commands"]


def test_robot_readme_terrain_table_is_current():
    from components.robot.terrain import preset_table_markdown

    assert preset_table_markdown() in (ROOT / "components" / "robot" / "README.md").read_text()


def test_a_filled_compiler_version_cache(monkeypatch):
    """Fills the build's compiler-version cache (with a stand-in compiler) for the test after this one."""
    import subprocess

    from components.fmi3 import build

    monkeypatch.setattr(subprocess, "run", lambda *a, **k: subprocess.CompletedProcess(a, 0, "cc 0.0\n", ""))
    assert build.compiler_version("stand-in-cc") == "cc 0.0\n" and build.compiler_version.cache_info().currsize


def test_the_guard_empties_the_compiler_version_cache_before_each_test():
    """Else a build whose compiler version is cached would never start a process, and pass the guard."""
    from components.fmi3 import build

    assert build.compiler_version.cache_info().currsize == 0


def test_the_unit_tier_refuses_a_build_even_a_cached_one():
    """tests/unit/conftest.py's guard: building the CPG FMU (a cache hit on a warm tree) is refused here."""
    from components.cpg import fmu as cpg_fmu
    from tests.unit.conftest import TierError

    with pytest.raises(TierError, match="started a process"):
        cpg_fmu.build()


def test_both_backends_implement_the_rollouts_interface():
    """learning/backends.py's Rollouts: the local processes and the Ray actors have every method with its
    parameters (the trainer steps either through it)."""
    import inspect

    from learning.backends import LocalRollouts, Rollouts
    from learning.ray_backend import RayRollouts

    methods = {name: inspect.signature(member) for name, member in vars(Rollouts).items()
               if callable(member) and not name.startswith("_")}
    assert set(methods) == {"reset", "step_async", "step_wait", "get_states", "set_states", "close"}
    for backend in (LocalRollouts, RayRollouts):
        for name, signature in methods.items():
            assert list(inspect.signature(getattr(backend, name)).parameters) == list(signature.parameters), \
                (backend.__name__, name)
