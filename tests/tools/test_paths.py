"""Output locations: checked before any computing, never overwritten unless asked (heaptransient.tools.paths)."""

from __future__ import annotations

import pytest

from heaptransient.errors import InputError, OutputExistsError
from heaptransient.tools.paths import (
    atomic_write_text,
    check_writable_dir,
    check_writable_file,
    refuse_existing_dir,
    refuse_existing_file,
    safe_name,
)

# /proc accepts no new files, even for root (whom chmod does not stop)
UNWRITABLE = "/proc/heaptransient-test"


def test_new_directory_in_writable_parent_is_accepted_and_not_created(tmp_path):
    target = tmp_path / "a" / "b"
    assert check_writable_dir(target) == target
    assert not (tmp_path / "a").exists()  # a check creates nothing
    assert list(tmp_path.iterdir()) == []  # and leaves no probe behind


def test_unwritable_directory_is_refused_naming_option_and_path():
    with pytest.raises(InputError, match=r"^--out /proc/heaptransient-test: cannot write in /proc"):
        check_writable_dir(UNWRITABLE)


def test_path_through_a_file_is_refused(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(InputError, match="is a file, not a directory"):
        check_writable_dir(tmp_path / "f" / "run")
    with pytest.raises(InputError, match="exists and is not a directory"):
        check_writable_dir(tmp_path / "f")
    with pytest.raises(InputError, match="is a file, not a directory"):
        check_writable_file(tmp_path / "f" / "table.csv")


def test_file_in_unwritable_place_or_onto_a_directory_is_refused(tmp_path):
    with pytest.raises(InputError, match="cannot write in /proc"):
        check_writable_file(UNWRITABLE + ".csv")
    with pytest.raises(InputError, match="is a directory; give a file name"):
        check_writable_file(tmp_path)


def test_non_empty_directory_is_refused_unless_overwrite(tmp_path):
    (tmp_path / "keep.txt").write_text("data")
    with pytest.raises(OutputExistsError, match="not empty; it holds X; give a new directory, or --overwrite"):
        refuse_existing_dir(tmp_path, overwrite=False, hint="it holds X")
    assert refuse_existing_dir(tmp_path, overwrite=True) == tmp_path
    assert (tmp_path / "keep.txt").read_text() == "data"  # checking never touches the contents
    empty = tmp_path / "empty"
    empty.mkdir()
    assert refuse_existing_dir(empty, overwrite=False) == empty


def test_existing_file_is_refused_unless_overwrite(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text("a\n")
    with pytest.raises(OutputExistsError, match="the file exists; give a new name, or --overwrite"):
        refuse_existing_file(path, overwrite=False)
    assert refuse_existing_file(path, overwrite=True) == path
    assert path.read_text() == "a\n"


@pytest.mark.parametrize("name", ["default", "fig9_profiles-W19", "sweep[width=19,flux=1]", "run 2", "é-run"])
def test_safe_names_pass(name):
    assert safe_name(name) == name


@pytest.mark.parametrize(
    "name", ["", ".", "..", "../x", "a/b", "a\\b", ".hidden", "-rf", " x", "x ", "a:b", "a\nb", "x" * 151]
)
def test_unsafe_names_are_refused(name):
    with pytest.raises(InputError, match=r"name = .* is invalid: must be a safe file name"):
        safe_name(name)


def test_atomic_write_replaces_whole_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "s.json"
    path.write_text("old")
    atomic_write_text(path, "new")
    assert path.read_text() == "new"
    assert [p.name for p in tmp_path.iterdir()] == ["s.json"]


def test_append_only_file_keeps_what_it_is_given_then_appends(tmp_path):
    from heaptransient.tools.paths import AppendOnlyFile

    path = tmp_path / "sub" / "log.txt"
    with AppendOnlyFile(path, "a\n") as log:
        log.append("b\n")
        assert path.read_text() == "a\nb\n"  # on disk before append returns
    path.write_text("a\nb\nhalf-writ")  # a crash cut the last line short
    with AppendOnlyFile(path, "a\nb\n") as log:  # the caller keeps the complete lines only
        log.append("c\n")
    assert path.read_text() == "a\nb\nc\n"
