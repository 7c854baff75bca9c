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
