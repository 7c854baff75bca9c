"""The shared FMI 3.0 plumbing: variable table, model description, build cache."""

from __future__ import annotations

import shutil
from dataclasses import replace
from pathlib import Path

from components.cpg import fmu as cpg_fmu
from components.fmi3.build import build_fmu, build_token


def test_token_changes_with_any_source(tmp_path: Path):
    spec = cpg_fmu.spec()
    generated = dict(spec.generate())
    files = {"model.c": b"int a;"}
    token = build_token(spec, generated, files)
    assert build_token(spec, generated, files) == token
    assert build_token(spec, generated, {"model.c": b"int b;"}) != token
    generated["cpg_casadi.c"] += "\n/* changed */"
    assert build_token(spec, generated, files) != token


def test_build_cache_rebuilds_only_on_change(tmp_path: Path):
    source_dir = tmp_path / "src"
    shutil.copytree(cpg_fmu.HERE, source_dir, ignore=shutil.ignore_patterns("__pycache__", "*.py"))
    spec = replace(cpg_fmu.spec(), sources=(source_dir / "model.c", source_dir / "model_internal.h"))
    first = build_fmu(spec, out_dir=tmp_path)
    assert first.rebuilt
    assert not build_fmu(spec, out_dir=tmp_path).rebuilt
    (source_dir / "model.c").write_text((source_dir / "model.c").read_text() + "\n/* edit */\n")
    again = build_fmu(spec, out_dir=tmp_path)
    assert again.rebuilt and again.token != first.token


def _build_supervisor(out_dir: str) -> tuple[bool, str]:
    from components.supervisor import fmu as supervisor_fmu

    result = build_fmu(supervisor_fmu.spec(), out_dir=Path(out_dir))
    return result.rebuilt, result.token


def test_processes_building_one_fmu_at_once_take_turns(tmp_path: Path):
    """Parallel runs whose sources changed each build on demand: one compiles, the others wait for it and find its
    FMU (before, they wrote one .partial file at once); no partial file is left behind."""
    import multiprocessing
    import zipfile

    with multiprocessing.get_context("spawn").Pool(3) as pool:
        results = pool.map(_build_supervisor, [str(tmp_path)] * 3)
    assert sorted(rebuilt for rebuilt, _ in results) == [False, False, True]
    assert len({token for _, token in results}) == 1
    assert zipfile.ZipFile(tmp_path / "supervisor.fmu").testzip() is None
    assert not list(tmp_path.glob("*.partial"))
