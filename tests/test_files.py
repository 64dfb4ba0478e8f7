"""The writer of the files and folders a user reads (``model/files.py``): whole or not
at all, with the modes the umask gives (tempfile's private 0600 and 0700 are not)."""

import os

import pytest

from parafmu.model import files

from conftest import mode, umask


@pytest.mark.parametrize("mask", [0o000, 0o022, 0o027, 0o077])
def test_umask_is_read_and_left_as_it_was(mask, monkeypatch):
    with umask(mask):
        assert files.umask() == mask
        assert files.file_mode() == 0o666 & ~mask
        assert files.folder_mode() == 0o777 & ~mask
        # without /proc: set and set back
        def no_proc(*args, **kwargs):
            raise OSError("no /proc")
        monkeypatch.setattr(files, "open", no_proc, raising=False)
        assert files.umask() == mask
        monkeypatch.undo()
        assert os.umask(mask) == mask   # still the block's umask


@pytest.mark.parametrize("mask, expected", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_atomic_file_has_the_umask_mode(tmp_path, mask, expected):
    target = tmp_path / "a.csv"
    with umask(mask):
        with files.atomic_file(target, "w", newline="") as out:
            out.write("x,y\r\n1,2\r\n")
            assert not target.exists()              # nothing there until it is whole
    assert target.read_bytes() == b"x,y\r\n1,2\r\n" and mode(target) == expected
    assert [p.name for p in tmp_path.iterdir()] == ["a.csv"]


def test_atomic_file_failing_leaves_the_earlier_file(tmp_path):
    target = tmp_path / "a.csv"
    target.write_text("earlier")
    with pytest.raises(ZeroDivisionError):
        with files.atomic_file(target, "wb") as out:
            out.write(b"half")
            1 / 0
    assert target.read_text() == "earlier"
    assert [p.name for p in tmp_path.iterdir()] == ["a.csv"]


@pytest.mark.parametrize("mask, expected", [(0o022, 0o755), (0o077, 0o700)])
def test_atomic_folder_replaces_with_the_umask_mode(tmp_path, mask, expected):
    target = tmp_path / "report"
    target.mkdir()
    (target / "old.md").write_text("an earlier report")
    with umask(mask):
        with files.atomic_folder(target) as stage:
            assert stage.parent == tmp_path and stage != target
            (stage / "summary.md").write_text("new")
            assert (target / "old.md").exists()     # the earlier one until the end
    assert mode(target) == expected and mode(target / "summary.md") == 0o666 & ~mask
    assert [p.name for p in target.iterdir()] == ["summary.md"]
    assert [p.name for p in tmp_path.iterdir()] == ["report"]


def test_atomic_folder_failing_leaves_the_earlier_folder(tmp_path):
    target = tmp_path / "report"
    target.mkdir()
    (target / "old.md").write_text("an earlier report")
    with pytest.raises(ZeroDivisionError):
        with files.atomic_folder(target) as stage:
            (stage / "summary.md").write_text("new")
            1 / 0
    assert [p.name for p in target.iterdir()] == ["old.md"]
    assert [p.name for p in tmp_path.iterdir()] == ["report"]
    with files.atomic_folder(tmp_path / "new") as stage:   # a folder not there before
        (stage / "a").write_text("a")
    assert (tmp_path / "new" / "a").read_text() == "a"
