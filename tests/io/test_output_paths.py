"""Output paths resolved and checked against the inputs and each other."""

import os

import pytest

from imekf.io.output_paths import OutputPathError, Outputs


def test_an_output_may_not_be_an_input_by_name_link_or_hard_link(tmp_path):
    log = tmp_path / "log.csv"
    log.write_text("x")
    (tmp_path / "soft.csv").symlink_to(log)
    os.link(log, tmp_path / "hard.csv")
    outputs = Outputs([log, None])
    for name in ("log.csv", "soft.csv", "hard.csv"):
        with pytest.raises(OutputPathError, match="is an input of this run"):
            outputs.file(tmp_path / name, "--out", (".csv",))
    assert outputs.file(tmp_path / "new.csv", "--out", (".csv",)) == tmp_path / "new.csv"


def test_two_outputs_may_not_be_one_file(tmp_path):
    outputs = Outputs([])
    outputs.file(tmp_path / "a.png", "--plot", (".png",))
    with pytest.raises(OutputPathError, match="also the output of --plot"):
        outputs.file(tmp_path / "a.png", "--other", (".png",))


def test_a_run_folder_may_exist_or_be_created_but_not_be_a_file(tmp_path):
    outputs = Outputs([])
    assert outputs.folder(tmp_path / "new" / "deeper", "--out") == tmp_path / "new" / "deeper"
    assert not (tmp_path / "new").exists()  # checked, not created
    (tmp_path / "f").write_text("x")
    with pytest.raises(OutputPathError, match="existing file"):
        Outputs([]).folder(tmp_path / "f", "--out")
    with pytest.raises(OutputPathError, match="is a file, not a folder"):
        Outputs([]).folder(tmp_path / "f" / "run", "--out")


def test_names_are_checked_by_length_before_any_lookup(tmp_path):
    limit = os.pathconf(tmp_path, "PC_NAME_MAX")
    with pytest.raises(OutputPathError, match=f"the file system allows {limit}"):
        Outputs([]).file(tmp_path / ("x" * (limit + 1)), "--out")
    Outputs([]).file(tmp_path / ("x" * limit), "--out")
