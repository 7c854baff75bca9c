"""Output files are never overwritten by accident, never written through a symlink, never half-written
(cosim/files.py; issue 19 row 10)."""

from __future__ import annotations

from pathlib import Path

import pytest

from components.errors import HexapodError
from cosim.files import partial_path, write_new


def test_a_new_file_is_written_and_no_partial_is_left(tmp_path: Path):
    out = tmp_path / "summary.json"
    write_new(out, b"{}", "the summary")
    assert out.read_bytes() == b"{}" and [p.name for p in tmp_path.iterdir()] == ["summary.json"]


def test_an_existing_file_is_kept_unless_overwrite(tmp_path: Path):
    out = tmp_path / "summary.json"
    out.write_text("first")
    with pytest.raises(HexapodError, match="exists already; the summary is never overwritten .add --force"):
        write_new(out, b"second", "the summary")
    assert out.read_text() == "first" and not partial_path(out).exists()
    write_new(out, b"second", "the summary", overwrite=True)
    assert out.read_text() == "second"


@pytest.mark.parametrize("dangling", [False, True])
def test_a_symlink_is_refused_and_replaced_not_followed(tmp_path: Path, dangling: bool):
    target = tmp_path / "victim.txt"
    if not dangling:
        target.write_text("precious")
    out = tmp_path / "summary.json"
    out.symlink_to(target)
    with pytest.raises(HexapodError, match="exists already"):
        write_new(out, b"{}", "the summary")
    write_new(out, b"{}", "the summary", overwrite=True)
    assert not out.is_symlink() and out.read_bytes() == b"{}"
    assert (target.read_text() == "precious") if not dangling else not target.exists()


def test_a_folder_that_cannot_take_the_file_is_named(tmp_path: Path):
    blocker = tmp_path / "afile"
    blocker.write_text("")
    with pytest.raises(HexapodError, match="cannot be written .Not a directory"):
        write_new(blocker / "summary.json", b"{}", "the summary")
