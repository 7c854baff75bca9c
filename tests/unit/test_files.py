"""Output files are never overwritten by accident, never written through a symlink, never half-written
(cosim/files.py; issue 19 row 10)."""

from __future__ import annotations

from pathlib import Path

import pytest

from components.errors import HexapodError
from cosim import files
from cosim.files import partial_path, refuse_existing, write_new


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


def test_refuse_existing_sees_a_dangling_symlink(tmp_path: Path):
    out = tmp_path / "out.json"
    refuse_existing(out, "the summary", overwrite=False)
    out.symlink_to(tmp_path / "nowhere")
    with pytest.raises(HexapodError, match="exists already"):
        refuse_existing(out, "the summary", overwrite=False)
    refuse_existing(out, "the summary", overwrite=True)


def test_without_hard_links_a_new_file_is_still_exclusive(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    """A file system without hard links (EPERM from link): exclusive creation and a copy instead."""
    import errno
    import os

    def no_link(*args: object) -> None:
        raise OSError(errno.EPERM, "Operation not permitted")

    monkeypatch.setattr(os, "link", no_link)
    out = tmp_path / "out.json"
    write_new(out, b"1", "the summary")
    with pytest.raises(HexapodError, match="exists already"):
        write_new(out, b"2", "the summary")
    assert out.read_bytes() == b"1" and [p.name for p in tmp_path.iterdir()] == ["out.json"]
    assert files.exists(out)


def test_a_write_that_fails_leaves_no_partial(tmp_path: Path):
    import resource

    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (1000, hard))
    try:
        with pytest.raises(HexapodError, match="cannot be written"):
            write_new(tmp_path / "out.json", b"x" * 5000, "the summary")
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
    assert list(tmp_path.iterdir()) == []


def test_a_name_as_long_as_the_folder_takes_can_be_written(tmp_path: Path):
    """Review: the partial name added 20 characters, so a 245-character name failed after the whole run."""
    out = tmp_path / ("x" * 250 + ".json")
    write_new(out, b"{}", "the summary")
    assert out.read_bytes() == b"{}"
