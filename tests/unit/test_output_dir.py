"""One writer per output folder (learning/output_dir.py): a held lock refuses a second writer, and a new training
refuses a folder that holds another's files."""

from __future__ import annotations

import pytest

from components.errors import HexapodError
from learning.output_dir import LOCK_NAME, OutputInUseError, exclusive, require_fresh


def test_a_second_writer_is_refused_while_the_first_holds_the_folder(tmp_path):
    out = tmp_path / "run"
    with exclusive(out, "training"):
        with pytest.raises(OutputInUseError, match="another training or sweep is writing there") as error:
            with exclusive(out, "sweep"):
                pass
        assert str(error.value).startswith(f"{out}: ") and "another --out" in str(error.value)
    with exclusive(out, "sweep"):                  # released: the next one gets it
        pass


def test_a_new_training_refuses_a_folder_with_files_but_not_its_own_lock(tmp_path):
    require_fresh(tmp_path / "missing")
    (tmp_path / LOCK_NAME).write_text("")
    require_fresh(tmp_path)
    (tmp_path / "training.mcap").write_bytes(b"x")
    with pytest.raises(HexapodError, match=r"not empty \(training.mcap\).*--force"):
        require_fresh(tmp_path)


def test_a_folder_that_cannot_be_made_is_named(tmp_path):
    (tmp_path / "file").write_text("")
    with pytest.raises(HexapodError, match="output folder cannot be made"):
        with exclusive(tmp_path / "file" / "run", "training"):
            pass
