"""The safe writer, tried on everything a path can be: devices, FIFOs, sockets, links,
folders, read-only places, a full disk, two writers at once, and a writer killed with -9.

Every special file is made inside pytest's temporary folder; no system path is used.
"""

from __future__ import annotations

import errno
import multiprocessing
import os
import signal
import socket
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from collabassess.exception import OutputError
from collabassess.fileio import (
    OutputExists,
    OutputRefused,
    check_folder,
    prepare_folder,
    write_atomic,
    write_bytes,
)
from tests.conftest import SPECS, run_cli


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


def test_new_file_gets_the_umask_mode_and_force_keeps_an_existing_mode(tmp_path: Path) -> None:
    old = os.umask(0o027)
    try:
        path = write_bytes(tmp_path / "a.txt", b"1", force=False)
        assert stat.S_IMODE(path.stat().st_mode) == 0o640
        os.umask(0o002)
        assert (
            stat.S_IMODE(write_bytes(tmp_path / "b.txt", b"1", force=False).stat().st_mode) == 0o664
        )
    finally:
        os.umask(old)
    target = tmp_path / "kept.txt"
    target.write_text("old")
    target.chmod(0o604)
    write_bytes(target, b"new", force=True)
    assert target.read_text() == "new" and stat.S_IMODE(target.stat().st_mode) == 0o604
    assert _leftovers(tmp_path) == []


def test_existing_file_needs_force(tmp_path: Path) -> None:
    target = tmp_path / "out.json"
    target.write_text("precious")
    with pytest.raises(OutputExists, match="force=True") as caught:
        write_atomic(target, "new", force=False)
    assert caught.value.parameter == "force" and target.read_text() == "precious"


def _fifo(tmp: Path) -> Path:
    path = tmp / "fifo"
    os.mkfifo(path)
    return path


def _socket(tmp: Path) -> Path:
    path = tmp / "sock"
    server = socket.socket(socket.AF_UNIX)
    server.bind(str(path))
    server.close()
    return path


def _device(tmp: Path) -> Path:
    path = tmp / "null"
    try:
        os.mknod(path, 0o666 | stat.S_IFCHR, os.makedev(1, 3))  # a /dev/null of our own
    except PermissionError:
        pytest.skip("making a device node needs root")
    return path


def _link(tmp: Path) -> Path:
    victim = tmp / "victim.txt"
    victim.write_text("keep me")
    link = tmp / "link.txt"
    link.symlink_to(victim)
    return link


def _folder(tmp: Path) -> Path:
    path = tmp / "adir"
    path.mkdir()
    return path


@pytest.mark.parametrize("make", [_fifo, _socket, _device, _link, _folder])
@pytest.mark.parametrize("force", [False, True])
def test_non_regular_targets_are_refused_even_with_force(tmp_path: Path, make, force) -> None:
    target = make(tmp_path)
    before = os.lstat(target)
    with pytest.raises(OutputRefused, match="only a regular file is replaced"):
        write_bytes(target, b"data", force=force)
    after = os.lstat(target)
    assert (after.st_mode, after.st_ino) == (before.st_mode, before.st_ino)
    if make is _link:
        assert (tmp_path / "victim.txt").read_text() == "keep me"
    assert _leftovers(tmp_path) == []


def test_cli_refuses_a_device_and_a_folder_with_exit_2(tmp_path: Path) -> None:
    device = _device(tmp_path)
    for target in (device, _folder(tmp_path)):
        result = run_cli("evaluate", str(SPECS / "rrc-internal.yaml"), "-o", str(target), "--force")
        assert result.returncode == 2, result.stderr
        assert str(target) in result.stderr and "Traceback" not in result.stderr
    assert stat.S_ISCHR(os.lstat(device).st_mode)


@pytest.mark.parametrize(
    ("relative", "reason"),
    [
        ("missing/x.json", "does not exist"),
        ("afile.yaml/x.json", "not a folder"),
        ("x" * 300 + ".json", "too long"),
    ],
)
def test_unusable_places_are_reported_with_the_reason(
    tmp_path: Path, relative: str, reason: str
) -> None:
    (tmp_path / "afile.yaml").write_text("a: 1\n")
    with pytest.raises(OutputRefused, match=reason):
        write_bytes(tmp_path / relative, b"x", force=False)
    result = run_cli("evaluate", str(SPECS / "rrc-internal.yaml"), "-o", str(tmp_path / relative))
    assert result.returncode == 2 and reason in result.stderr
    assert _leftovers(tmp_path) == []


@pytest.mark.parametrize("code", [errno.EACCES, errno.EROFS, errno.ENOSPC, errno.EDQUOT])
def test_os_failures_while_writing_become_located_errors(
    tmp_path: Path, monkeypatch, code: int
) -> None:
    real_write = os.fdopen

    def failing_fdopen(fd, *args, **kwargs):
        handle = real_write(fd, *args, **kwargs)

        def write(data):
            raise OSError(code, os.strerror(code))

        handle.write = write
        return handle

    monkeypatch.setattr(os, "fdopen", failing_fdopen)
    with pytest.raises(OutputRefused) as info:
        write_bytes(tmp_path / "x.json", b"data", force=False)
    assert "x.json" in str(info.value)
    assert not (tmp_path / "x.json").exists() and _leftovers(tmp_path) == []


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_read_only_folder(tmp_path: Path) -> None:
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        with pytest.raises(OutputRefused, match="permission denied"):
            write_bytes(folder / "x", b"1", force=False)
    finally:
        folder.chmod(0o755)


def _race(path: str, barrier, results) -> None:
    barrier.wait()
    try:
        write_bytes(Path(path), f"{os.getpid()}\n".encode(), force=False)
        results.put("won")
    except OutputExists:
        results.put("lost")


def test_two_writers_without_force_never_both_succeed(tmp_path: Path) -> None:
    context = multiprocessing.get_context("fork")
    for round_ in range(20):
        target = tmp_path / f"r{round_}.txt"
        barrier, results = context.Barrier(2), context.Queue()
        workers = [
            context.Process(target=_race, args=(str(target), barrier, results)) for _ in range(2)
        ]
        for w in workers:
            w.start()
        for w in workers:
            w.join(10)
        outcomes = sorted(results.get(timeout=5) for _ in workers)
        assert outcomes == ["lost", "won"], round_
        assert target.read_text().strip().isdigit()
    assert _leftovers(tmp_path) == []


_SLOW_WRITER = """
import os, sys, time
from pathlib import Path
import collabassess.fileio as fileio
fileio._UNNAMED_LINKS = sys.argv[2] == "unnamed"  # "named": the temporary file has a name
real = os.fsync
def slow(fd):
    print("writing", flush=True)
    time.sleep(60)
    real(fd)
os.fsync = slow
fileio.write_bytes(Path(sys.argv[1]), b"x" * 1000, force=False)
"""


def _unnamed_files_here(folder: Path) -> bool:
    try:
        os.close(os.open(folder, getattr(os, "O_TMPFILE", 0) | os.O_RDWR, 0o600))
    except (OSError, ValueError):
        return False
    return hasattr(os, "O_TMPFILE") and Path("/proc/self/fd").is_dir()


def _slow_writer(target: Path, kind: str) -> subprocess.Popen[str]:
    writer = subprocess.Popen(
        [sys.executable, "-c", _SLOW_WRITER, str(target), kind],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert writer.stdout is not None and writer.stdout.readline().strip() == "writing"
    return writer


def test_kill_9_leaves_no_partial_target_and_the_next_write_sweeps_the_leftover(
    tmp_path: Path,
) -> None:
    target = tmp_path / "out.csv"
    writer = _slow_writer(target, "named")
    writer.send_signal(signal.SIGKILL)
    writer.wait(10)
    assert not target.exists()
    assert len(_leftovers(tmp_path)) == 1  # the dead writer's temporary file
    write_bytes(target, b"fresh", force=False)
    assert target.read_bytes() == b"fresh" and _leftovers(tmp_path) == []


def test_kill_9_of_a_writer_with_an_unnamed_file_leaves_nothing(tmp_path: Path) -> None:
    if not _unnamed_files_here(tmp_path):
        pytest.skip("no O_TMPFILE on this file system")
    target = tmp_path / "out.csv"
    writer = _slow_writer(target, "unnamed")
    writer.send_signal(signal.SIGKILL)
    writer.wait(10)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("kind", ["named", "unnamed"])
@pytest.mark.parametrize("name", ["SIGTERM", "SIGHUP", "SIGQUIT"])
def test_an_ending_signal_during_a_write_removes_the_temporary_file(
    tmp_path: Path, name: str, kind: str
) -> None:
    target = tmp_path / "out.csv"
    writer = _slow_writer(target, kind)
    writer.send_signal(getattr(signal, name))
    writer.wait(10)
    time.sleep(0.1)
    assert writer.returncode != 0
    assert list(tmp_path.iterdir()) == []


def test_a_write_where_unnamed_files_cannot_be_linked_falls_back_to_a_copy(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import collabassess.fileio as fileio

    if not _unnamed_files_here(tmp_path):
        pytest.skip("no O_TMPFILE on this file system")
    real_link = os.link

    def no_proc_links(source, target, *args, **kwargs):  # as in some containers
        if str(source).startswith("/proc/"):
            raise OSError(errno.EXDEV, "Invalid cross-device link")
        return real_link(source, target, *args, **kwargs)

    monkeypatch.setattr(os, "link", no_proc_links)
    monkeypatch.setattr(fileio, "_UNNAMED_LINKS", True)
    (tmp_path / "kept.txt").write_text("old")
    (tmp_path / "kept.txt").chmod(0o604)
    write_bytes(tmp_path / "kept.txt", b"new", force=True)
    write_bytes(tmp_path / "new.txt", b"1", force=False)
    assert (tmp_path / "kept.txt").read_text() == "new" and (
        tmp_path / "new.txt"
    ).read_text() == "1"
    assert stat.S_IMODE((tmp_path / "kept.txt").stat().st_mode) == 0o604
    assert _leftovers(tmp_path) == [] and fileio._UNNAMED_LINKS is False


def test_dash_means_standard_output(tmp_path: Path) -> None:
    result = run_cli(
        "evaluate", str(SPECS / "rrc-internal.yaml"), "-f", "csv", "-o", "-", cwd=tmp_path
    )
    assert result.returncode == 0 and result.stdout.startswith("task_plan,")
    assert list(tmp_path.iterdir()) == []


def test_empty_name_and_dot_are_refused(tmp_path: Path) -> None:
    for name in ("", "."):
        result = run_cli("evaluate", str(SPECS / "rrc-internal.yaml"), "-o", name, cwd=tmp_path)
        assert result.returncode == 2 and "Traceback" not in result.stderr


def test_a_file_given_as_a_folder_is_named_a_file_and_refused_before_the_work(
    tmp_path: Path,
) -> None:
    """``report -o SPEC`` and ``anova --plot FILE``: "it is a file", and nothing printed first."""
    spec = tmp_path / "k.yaml"
    spec.write_text((SPECS / "rrc-internal.yaml").read_text())
    report = run_cli("report", str(spec), "-o", str(spec), "-q", "--no-plots")
    assert report.returncode == 2
    assert f"cannot write into {spec}: it is a file, not a folder" in report.stderr
    table = tmp_path / "a.csv"
    table.write_text("A,y\n-,1\n+,2\n-,1.5\n+,2.5\n")
    anova = run_cli("anova", str(table), "--factors", "A", "--response", "y", "--plot", str(spec))
    assert anova.returncode == 2 and anova.stdout == ""
    assert "it is a file, not a folder" in anova.stderr
    assert spec.read_text() == (SPECS / "rrc-internal.yaml").read_text()


def test_folders(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputRefused, match="it is a file, not a folder"):
        prepare_folder(tmp_path / "file", force=True)
    with pytest.raises(OutputRefused, match="does not exist"):
        check_folder(tmp_path / "no" / "sub", force=True)
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "keep").write_text("x")
    with pytest.raises(OutputExists):
        prepare_folder(busy, force=False)
    assert prepare_folder(busy, force=True) == busy and (busy / "keep").exists()
    link = tmp_path / "dirlink"
    link.symlink_to(busy)
    with pytest.raises(OutputError, match="symbolic link"):
        prepare_folder(link, force=True)


def test_simulate_refused_for_a_statistic_writes_nothing(tmp_path: Path) -> None:
    out = tmp_path / "sim"
    result = run_cli(
        "simulate", "pih", "--replicates", "2", "--seed", "1", "-o", str(out), "-q", "--no-plots"
    )
    if result.returncode == 0:
        assert (out / "report.md").exists()
    else:
        assert result.returncode == 2 and "Traceback" not in result.stderr
        assert not out.exists()


def test_existing_plots_are_refused_before_the_output_is_written(tmp_path: Path) -> None:
    """``evaluate --sensitivity --plot DIR -o FILE`` a second time wrote FILE, then failed
    on the first plot, so a third run failed on FILE: the plots are checked first now."""
    args = ["evaluate", str(SPECS / "kitting.yaml"), "--sensitivity", "-q"]
    args += ["--plot", str(tmp_path / "plots"), "-o", str(tmp_path / "out.txt")]
    assert run_cli(*args).returncode == 0
    (tmp_path / "out.txt").unlink()
    again = run_cli(*args)
    assert again.returncode == 2 and "levers_kitting_CAM2.png exists" in again.stderr
    assert not (tmp_path / "out.txt").exists()
    assert run_cli(*args, "--force").returncode == 0
