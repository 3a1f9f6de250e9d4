"""atomic_write and helpers: all or nothing."""

from __future__ import annotations

import os
import stat

import pytest

from imekf.errors import ParameterError
from imekf.io.atomic import (
    FileSet,
    atomic_open,
    atomic_write,
    atomic_write_bytes,
    atomic_write_text,
)


class Boom(Exception):
    pass


def test_success_creates_file_and_leaves_no_temp(tmp_path):
    target = tmp_path / "out.txt"
    with atomic_write(target) as temp:
        assert temp.parent == tmp_path
        assert temp.name.startswith(".out.tmp-") and temp.suffix == ".txt"
        assert temp.exists() and not target.exists()
        temp.write_text("new")
    assert target.read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]


def test_success_replaces_existing(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("old")
    with atomic_write(target) as temp:
        temp.write_text("new")
    assert target.read_text() == "new"
    assert len(list(tmp_path.iterdir())) == 1


def test_failure_leaves_no_file(tmp_path):
    target = tmp_path / "out.txt"
    with pytest.raises(Boom), atomic_write(target) as temp:
        temp.write_text("partial")
        raise Boom
    assert list(tmp_path.iterdir()) == []


def test_failure_keeps_old_file(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("old")
    with pytest.raises(Boom), atomic_write(target) as temp:
        temp.write_text("partial")
        raise Boom
    assert target.read_text() == "old"
    assert list(tmp_path.iterdir()) == [target]


def test_interrupt_keeps_old_file(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("old")
    with pytest.raises(KeyboardInterrupt), atomic_open(target) as handle:
        handle.write("partial")
        raise KeyboardInterrupt
    assert target.read_text() == "old"
    assert list(tmp_path.iterdir()) == [target]


def test_writer_removing_temp_raises_and_keeps_old(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("old")
    with pytest.raises(FileNotFoundError), atomic_write(target) as temp:
        temp.unlink()
    assert target.read_text() == "old"


def test_keeps_permissions_of_replaced_file(tmp_path):
    target = tmp_path / "private.txt"
    target.write_text("old")
    target.chmod(0o600)
    atomic_write_text(target, "new")
    assert stat.S_IMODE(target.stat().st_mode) == 0o600


def test_new_file_gets_umask_permissions(tmp_path):
    umask = os.umask(0o022)
    os.umask(umask)
    target = tmp_path / "new.txt"
    atomic_write_text(target, "x")
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~umask


def test_text_and_bytes_helpers(tmp_path):
    atomic_write_text(tmp_path / "a.txt", "line\r\nnext\n")
    assert (tmp_path / "a.txt").read_bytes() == b"line\r\nnext\n"
    atomic_write_bytes(tmp_path / "b.bin", b"\x00\x01", durable=False)
    assert (tmp_path / "b.bin").read_bytes() == b"\x00\x01"
    with atomic_open(tmp_path / "c.bin", "wb") as handle:
        handle.write(b"abc")
    assert (tmp_path / "c.bin").read_bytes() == b"abc"


def test_bad_mode(tmp_path):
    with (
        pytest.raises(ParameterError, match=r"mode='a'.*'w', 'wt', 'wb'"),
        atomic_open(tmp_path / "x.txt", "a"),
    ):
        pass
    assert list(tmp_path.iterdir()) == []


def test_missing_directory(tmp_path):
    with (
        pytest.raises(FileNotFoundError, match="directory does not exist"),
        atomic_write(tmp_path / "no" / "out.txt"),
    ):
        pass


def test_symlink_is_written_through(tmp_path):
    real = tmp_path / "real.txt"
    real.write_text("old")
    link = tmp_path / "link.txt"
    link.symlink_to(real)
    atomic_write_text(link, "new")
    assert link.is_symlink() and real.read_text() == "new"


def test_savefig_infers_format_from_kept_suffix(tmp_path):
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    figure = Figure(figsize=(1, 1))
    figure.add_subplot().plot([0, 1], [1, 0])
    for name, magic in (("fig.png", b"\x89PNG"), ("fig.pdf", b"%PDF")):
        with atomic_write(tmp_path / name) as temp:
            figure.savefig(temp)
        assert (tmp_path / name).read_bytes().startswith(magic)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig.pdf", "fig.png"]


def _dead_pid() -> int:
    """A process id that belongs to no running process."""
    import subprocess
    import sys

    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_stale_temporaries_of_dead_processes_are_swept(tmp_path):
    dead = tmp_path / f".est.tmp-{_dead_pid()}-0123abcd.csv"
    alive = tmp_path / f".est.tmp-{os.getppid()}-0123abcd.csv"    # a running process's
    mine = tmp_path / f".other.tmp-{os.getpid()}-89abcdef.png"
    unrelated = tmp_path / ".est.tmp-notapid.csv"
    for path in (dead, alive, mine, unrelated):
        path.write_text("x")
    atomic_write_text(tmp_path / "est.csv", "new")
    assert not dead.exists()
    assert alive.exists() and mine.exists() and unrelated.exists()
    assert (tmp_path / "est.csv").read_text() == "new"


def test_temporary_name_fits_the_name_limit_for_any_legal_name(tmp_path):
    limit = os.pathconf(tmp_path, "PC_NAME_MAX")
    name = "n" * (limit - 4) + ".csv"  # the longest legal name
    with atomic_write(tmp_path / name) as temp:
        assert len(os.fsencode(temp.name)) <= limit
        assert temp.suffix == ".csv" and f".tmp-{os.getpid()}-" in temp.name
        temp.write_text("x")
    assert (tmp_path / name).read_text() == "x"


def test_an_interrupt_right_after_the_temporary_is_created_leaves_nothing(tmp_path, monkeypatch):
    """The window a signal hit in practice: the file exists, the writer has not begun."""
    import imekf.io.atomic as atomic

    real_close = os.close

    def interrupted_close(fd):
        real_close(fd)
        raise KeyboardInterrupt

    monkeypatch.setattr(atomic.os, "close", interrupted_close)
    with pytest.raises(KeyboardInterrupt), atomic_write(tmp_path / "out.csv"):
        pass
    monkeypatch.undo()
    assert list(tmp_path.iterdir()) == []


# --- FileSet: files written together, all or none -------------------------------------

def _tree(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def test_a_file_set_appears_whole_when_complete(tmp_path):
    (tmp_path / "kept.txt").write_text("old")
    with FileSet() as files:
        files.write_text(tmp_path / "new" / "a.txt", "a")
        with files.writing(tmp_path / "kept.txt") as temp:
            temp.write_text("replaced")
        assert _tree(tmp_path) != ["kept.txt", "new", "new/a.txt"]  # not yet in place
        assert (tmp_path / "kept.txt").read_text() == "old"
    assert (tmp_path / "new" / "a.txt").read_text() == "a"
    assert (tmp_path / "kept.txt").read_text() == "replaced"
    assert _tree(tmp_path) == ["kept.txt", "new", "new/a.txt"]


@pytest.mark.parametrize("exc", [OSError(28, "No space left on device"), KeyboardInterrupt()],
                         ids=["disk-full", "ctrl-c"])
def test_a_file_set_that_fails_leaves_nothing(tmp_path, exc):
    (tmp_path / "kept.txt").write_text("old")
    with pytest.raises(type(exc)) as raised, FileSet() as files:
        files.write_text(tmp_path / "deep" / "er" / "a.txt", "a")
        files.write_text(tmp_path / "kept.txt", "new")
        with files.writing(tmp_path / "deep" / "b.csv"):
            raise exc
    assert _tree(tmp_path) == ["kept.txt"] and (tmp_path / "kept.txt").read_text() == "old"
    if isinstance(exc, OSError):  # named by the file being written, not its temporary
        assert raised.value.filename == str(tmp_path / "deep" / "b.csv")
        assert "No space left on device" in raised.value.strerror


def test_a_replaced_folder_holds_only_the_new_files(tmp_path):
    run = tmp_path / "run"
    (run / "old-traces").mkdir(parents=True)
    (run / "stale.png").write_text("old")
    (run / "metrics.json").write_text("old")
    with pytest.raises(KeyboardInterrupt), FileSet() as files:  # a failed run: the old stays
        files.folder(run, replace=True)
        files.write_text(run / "metrics.json", "new")
        raise KeyboardInterrupt
    assert _tree(tmp_path) == ["run", "run/metrics.json", "run/old-traces", "run/stale.png"]
    with FileSet() as files:
        files.folder(run, replace=True)
        files.write_text(run / "metrics.json", "new")
        files.write_text(run / "traces" / "a.csv", "t\n")
    assert _tree(tmp_path) == ["run", "run/metrics.json", "run/traces", "run/traces/a.csv"]
    assert (run / "metrics.json").read_text() == "new"
