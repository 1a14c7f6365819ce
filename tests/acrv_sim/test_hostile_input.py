"""The last hostile inputs of issue #29 (item 5): each gets one line `acrv: error: <key/file>:
<value>: <what is allowed>`, the right exit status (2 for a user error, 1 for a file system that
gave out), and leaves nothing behind (no file written, the data that was there intact).

Commands run in this process through ``acrv_sim.cli.main`` where they can; ``./acrv`` itself
(its help, its environment) as a subprocess."""

from __future__ import annotations

import errno
import hashlib
import os
import socket
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

from acrv_sim import cli

REPO = Path(__file__).resolve().parents[2]
LONGEST_LINE = 700


def run_cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str]:
    """cli.main's exit status (argparse's exit too) and stderr."""
    try:
        code = cli.main(list(argv))
    except SystemExit as stop:
        code = int(stop.code or 0)
    return code, capsys.readouterr().err


def assert_one_line(
    code: int, err: str, *fragments: str, status: int = 2, progress: str | None = None
) -> None:
    """One error line (besides the command's progress lines starting with `progress`)."""
    assert code == status, err
    assert "Traceback" not in err and "usage:" not in err, err
    lines = [line for line in err.splitlines() if line.strip()]
    if progress is not None:
        lines = [line for line in lines if not line.startswith(progress)]
    assert len(lines) == 1, err[:2000]
    assert lines[0].startswith("acrv: error: "), lines[0]
    assert "internal error" not in lines[0], lines[0]
    assert len(lines[0]) <= LONGEST_LINE, lines[0][:2000]
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


def tree_digest(root: Path) -> dict[str, str]:
    """{relative path: sha256} of every file under root (hidden ones too)."""
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


# -- command-line values -----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("argv", "fragments"),
    [
        (["run", "--seed", "1e99"], ("--seed: 1e99: expected an integer",)),
        (["export", "somewhere", "--format", "xml"], ("--format: xml: expected one of",)),
        (["node", "navigation"], ("--domain", "required")),
        (["run", "--no-such-option"], ("--no-such-option", "not an argument")),
        (["montecarlo", "--runs", "many"], ("--runs: many: expected an integer",)),
        (["no-such-command"], ("COMMAND: no-such-command", "expected one of")),
    ],
)
def test_argparse_errors_are_one_line(
    argv: list[str],
    fragments: tuple[str, ...],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(tmp_path)
    code, err = run_cli(capsys, *argv, *(["--out", "out"] if argv[0] == "run" else []))
    assert_one_line(code, err, *fragments)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("digits", [4301, 5000])
def test_an_integer_longer_than_python_reads_is_one_line(
    digits: int, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    code, err = run_cli(capsys, "run", "--engine", "inprocess", "--out", str(out),
                        "--set", f"termination.max_time_s={'9' * digits}")  # fmt: skip
    assert_one_line(code, err, "termination.max_time_s", "more than 4300 digits")
    assert not out.exists()
    config = tmp_path / "c.yaml"
    config.write_text(f"termination:\n  max_time_s: {'9' * digits}\n")
    code, err = run_cli(capsys, "run", "--engine", "inprocess", "--out", str(out),
                        "--config", str(config))  # fmt: skip
    assert_one_line(code, err, str(config), "more than 4300 digits")
    assert not out.exists()


def _acrv(*argv: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(REPO / "acrv"), *argv], capture_output=True,
                          text=True, cwd=cwd, timeout=600)  # fmt: skip


def test_acrv_help_lists_every_command(tmp_path: Path) -> None:
    """The truth: the subcommands the product CLI registers."""
    parser, _ = cli.build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    commands = set(sub.choices)  # type: ignore[arg-type]
    result = _acrv("--help", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    listed = {line.split()[0] for line in result.stdout.splitlines() if line.startswith("  ")}
    assert commands <= listed, commands - listed


def test_acrv_env_python_m_never_imports_a_module_of_the_current_directory(
    tmp_path: Path,
) -> None:
    (tmp_path / "acrv_sim.py").write_text("print('the impostor ran'); raise SystemExit(7)\n")
    result = _acrv("env", "--", "python", "-W", "ignore", "-m", "acrv_sim.cli", "--help",
                   cwd=tmp_path)  # fmt: skip
    assert result.returncode == 0, result.stdout + result.stderr
    assert "impostor" not in result.stdout
    assert "usage: ./acrv" in result.stdout


# -- ./acrv bag repair ---------------------------------------------------------------------------


def _bag(path: Path, messages: int = 40) -> Path:
    """A rosbag2 v9 MCAP bag of std_msgs/String messages."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    connection = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=store)
    for i in range(messages):
        message = store.types["std_msgs/msg/String"](data=f"hello {i}")
        writer.write(
            connection, 1_000_000 * (i + 1), store.serialize_cdr(message, message.__msgtype__)
        )
    writer.close()
    return path


def _viz_mcap(path: Path) -> Path:
    """An MCAP file like DIR/viz.mcap: Foxglove channels, protobuf schemas (no rosbag2 bag)."""
    from mcap.writer import Writer

    with path.open("wb") as stream:
        writer = Writer(stream)
        writer.start()
        schema = writer.register_schema("foxglove.SceneUpdate", "protobuf", b"\x0a\xff\xfe\x00")
        channel = writer.register_channel("/scene", "protobuf", schema)
        writer.add_message(channel, log_time=1, data=b"\x01\x02", publish_time=1)
        writer.finish()
    return path


def _cut_off_run(run: Path) -> Path:
    """A run directory whose recorder was killed: bag/ without metadata and footer, viz.mcap."""
    bag = _bag(run / "bag")
    (bag / "metadata.yaml").unlink()
    mcap = next(bag.glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size * 3 // 4])
    _viz_mcap(run / "viz.mcap")
    return run


def test_bag_repair_of_a_run_directory_repairs_its_bag_not_viz_mcap(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from acrv_sim.recording.bag_repair import is_complete

    run = _cut_off_run(tmp_path / "run")
    viz = (run / "viz.mcap").read_bytes()
    code, err = run_cli(capsys, "bag", "repair", str(run))
    assert code == 0, err
    assert is_complete(run / "bag")
    assert (run / "viz.mcap").read_bytes() == viz
    assert not (run / ".repair").exists() and not (run / "bag" / ".repair").exists()


def test_bag_repair_of_a_foreign_mcap_is_one_line_and_touches_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _viz_mcap(tmp_path / "viz.mcap")
    before = tree_digest(tmp_path)
    code, err = run_cli(capsys, "bag", "repair", str(tmp_path))
    assert_one_line(code, err, "viz.mcap", "protobuf", "not a rosbag2 bag")
    assert tree_digest(tmp_path) == before


def test_bag_repair_on_a_full_disk_leaves_the_bag_as_it_was(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from rosbags.rosbag2 import Writer

    run = _cut_off_run(tmp_path / "run")
    before = tree_digest(run)

    def no_space(self: object, *args: object, **kwargs: object) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(Writer, "write", no_space)
    code, err = run_cli(capsys, "bag", "repair", str(run))
    assert_one_line(code, err, "no space left on device", "left as it was", status=1)
    assert tree_digest(run) == before


# -- ./acrv node --params ------------------------------------------------------------------------

PARAM_FILES = {
    "binary": (bytes(range(256)) * 4, ("not a UTF-8 text file",)),
    "python-tag": (
        b"/acrv/navigation:\n  ros__parameters: !!python/object/apply:os.system [ls]\n",
        ("could not determine a constructor",),
    ),
    "local-tag": (b"/acrv/navigation: !secret\n  ros__parameters: {}\n", ("constructor",)),
    "no-section": (b"/acrv/guidance:\n  ros__parameters: {x: 1}\n", ("/acrv/navigation",)),
    "mixed-list": (
        b"/acrv/navigation:\n  ros__parameters:\n    wait_for_nodes: [plant, 3]\n",
        ("wait_for_nodes", "a non-empty list of one of them"),
    ),
    "null": (b"/acrv/navigation:\n  ros__parameters:\n    seed: ~\n", ("seed", "None")),
    "huge-int": (
        b"/acrv/navigation:\n  ros__parameters:\n    seed: 99999999999999999999\n",
        ("seed", "99999999999999999999"),
    ),
}


@pytest.mark.parametrize("case", sorted(PARAM_FILES))
def test_node_with_a_bad_params_file_is_one_line(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data, fragments = PARAM_FILES[case]
    params = tmp_path / "params.yaml"
    params.write_bytes(data)
    code, err = run_cli(capsys, "node", "navigation", "--domain", "77", "--params", str(params))
    assert_one_line(code, err, "--params", str(params), *fragments)
    assert [p.name for p in tmp_path.iterdir()] == ["params.yaml"]


def test_a_run_params_file_passes_the_node_check(tmp_path: Path) -> None:
    """The check refuses only what rcl refuses: the file ./acrv params writes passes it."""
    from acrv_sim.commands.node import NODE_NAMES, check_params_file

    params = tmp_path / "params.yaml"
    assert cli.main(["params", "--out", str(params)]) == 0
    for name in NODE_NAMES:
        check_params_file(params, name)


# -- ./acrv montecarlo -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("argv", "fragments"),
    [
        (["--runs", "10000000000"], ("montecarlo.runs (--runs)", "10000000000", "1,000,000")),
        (["--runs", "1000001"], ("1000001", "1,000,000")),
        (["--set", f"montecarlo.runs={'9' * 5000}"], ("montecarlo.runs", "4300 digits")),
        (["--batch-size", "100000000"], ("montecarlo.batch_size", "10,000")),
    ],
)
def test_a_campaign_too_large_is_refused_before_anything_is_written(
    argv: list[str], fragments: tuple[str, ...], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "mc"
    code, err = run_cli(capsys, "montecarlo", "--out", str(out), *argv)
    assert_one_line(code, err, *fragments)
    assert not out.exists()


@pytest.fixture
def listener() -> Iterator[tuple[str, list[bytes]]]:
    """A TCP listener on 127.0.0.1 that is not Dask: it answers each connection with the next
    of the replies the test puts in the list (or silence), then closes it."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen()
    replies: list[bytes] = []

    def serve() -> None:
        while True:
            try:
                connection, _ = server.accept()
            except OSError:
                return
            with connection:
                if replies:
                    connection.sendall(replies.pop(0))

    threading.Thread(target=serve, daemon=True).start()
    yield f"tcp://127.0.0.1:{server.getsockname()[1]}", replies
    server.close()


@pytest.mark.parametrize(
    "reply",
    [
        b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n",  # 'HTTP/1.1' = 3.5e18 bytes
        b"\xff" * 8,  # an exabyte frame, the MemoryError of Dask's own client
        b"\x20\x00\x00\x00\x00\x00\x00\x00" + b"\x00" * 32,  # a frame of 0 parts
        b"",  # nothing: closed at once
    ],
)
def test_a_listener_that_is_not_dask_is_refused_before_anything_is_written(
    reply: bytes,
    listener: tuple[str, list[bytes]],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    address, replies = listener
    replies.append(reply)
    out = tmp_path / "mc"
    code, err = run_cli(capsys, "montecarlo", "--runs", "2", "--scheduler", address,
                        "--out", str(out))  # fmt: skip
    assert_one_line(code, err, f"--scheduler: {address}", "not a Dask scheduler")
    assert not out.exists()


@pytest.mark.parametrize("address", ["http://[::", "tcp://[::1", "tcp://[zz]:1"])
def test_a_scheduler_address_urllib_cannot_split_is_one_line(
    address: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "mc"
    code, err = run_cli(capsys, "montecarlo", "--runs", "2", "--scheduler", address,
                        "--out", str(out))  # fmt: skip
    assert_one_line(code, err, "--scheduler", "Dask scheduler")
    assert not out.exists()


def test_a_dask_greeting_passes_the_scheduler_check() -> None:
    """The probe's truth is Dask's own framing (distributed.protocol.utils)."""
    from distributed.protocol.utils import pack_frames

    from acrv_sim.engines.montecarlo import _dask_greeting_problem

    frames = pack_frames([b"\x83\xa1a\x01", b"xyz"])
    a, b = socket.socketpair()
    with a, b:
        a.sendall(len(frames).to_bytes(8, "little") + frames)
        b.settimeout(2.0)
        assert _dask_greeting_problem(b) is None


def test_resume_of_a_campaign_being_flown_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from acrv_sim.campaigns.campaign import CampaignLock, load_campaign, write_campaign_file

    out = tmp_path / "mc"
    out.mkdir()
    write_campaign_file(out, load_campaign(runs=4, batch_size=2))  # a campaign not yet flown
    flying = CampaignLock(out)  # held, as by the process flying it
    before = tree_digest(out)
    try:
        code, err = run_cli(capsys, "montecarlo", "--out", str(out), "--resume", "--workers", "0")
        assert_one_line(code, err, f"--out: {out}", "being flown by another process",
                        f"pid {os.getpid()}")  # fmt: skip
        assert tree_digest(out) == before
    finally:
        flying.release()
    CampaignLock(out).release()  # the refused resume held nothing


# -- outputs that cannot be written ----------------------------------------------------------------


@pytest.fixture
def read_only_dir(tmp_path: Path) -> Iterator[Path]:
    """A directory nothing can be written to: a read-only tmpfs as root, else mode 0555."""
    path = tmp_path / "ro"
    path.mkdir()
    if os.geteuid() == 0:
        mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(path)],
                                 capture_output=True)  # fmt: skip
        if mounted.returncode != 0:
            pytest.skip(f"cannot mount a read-only tmpfs: {mounted.stderr!r}")
        try:
            yield path
        finally:
            subprocess.run(["umount", str(path)], check=False)
    else:
        path.chmod(0o555)
        yield path
        path.chmod(0o755)


@pytest.mark.parametrize(
    "argv",
    [
        ["params", "--out", "{ro}/params.yaml"],
        ["params", "--out", "{ro}/params.yaml", "--set", "vehicle.mass_kg=5900"],
        ["export", "{tmp}", "--out", "{ro}/export"],
        ["report", "{tmp}", "--out", "{ro}/report"],
        ["montecarlo", "--runs", "2", "--out", "{ro}/mc"],
        ["run", "--engine", "inprocess", "--out", "{ro}/run"],
    ],
    ids=lambda argv: "-".join(a for a in argv if not a.startswith("{"))[:40],
)
def test_an_out_that_cannot_be_written_is_one_line(
    argv: list[str], read_only_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = [a.format(ro=read_only_dir, tmp=tmp_path) for a in argv]
    code, err = run_cli(capsys, *argv)
    assert_one_line(code, err, "--out", str(read_only_dir))
    assert list(read_only_dir.iterdir()) == []


def test_params_over_a_directory_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, err = run_cli(capsys, "params", "--out", str(tmp_path))
    assert_one_line(code, err, "--out", str(tmp_path), "is a directory")
    assert list(tmp_path.iterdir()) == []


def test_a_full_disk_under_a_run_leaves_no_half_written_summary(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """summary.json is the last file a run writes; a disk that fills up then gives one line
    (exit 1) and no summary.json rather than an empty one (the in-process engine; the ROS
    engine's runner writes the summary through the same function)."""
    import acrv_sim.files as files

    real = files.os.fdopen

    class FullStream:
        def __init__(self, stream: object) -> None:
            self.stream = stream

        def __enter__(self) -> FullStream:
            return self

        def __exit__(self, *exc: object) -> None:
            self.stream.close()  # type: ignore[attr-defined]

        def write(self, text: str) -> int:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(files.os, "fdopen", lambda fd, mode: FullStream(real(fd, mode)))
    out = tmp_path / "run"
    code, err = run_cli(capsys, "run", "--engine", "inprocess", "--quiet", "--out", str(out),
                        "--set", "termination.max_time_s=1")  # fmt: skip
    assert_one_line(code, err, f"--out: {out}", "no space left on device", "no summary.json",
                    status=1, progress="acrv run: ")  # fmt: skip
    assert not (out / "summary.json").exists()
    assert not [p for p in out.iterdir() if p.name.startswith(".summary.json")]


def test_params_on_a_full_disk_writes_neither_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import acrv_sim.files as files

    real_replace = files.os.replace
    calls: list[str] = []

    def replace(src: str, dst: str) -> None:
        calls.append(str(dst))
        if str(dst).endswith("params.yaml"):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real_replace(src, dst)

    monkeypatch.setattr(files.os, "replace", replace)
    code, err = run_cli(capsys, "params", "--out", str(tmp_path / "params.yaml"),
                        "--set", "vehicle.mass_kg=5900")  # fmt: skip
    assert_one_line(code, err, "--out", "no space left on device", status=1)
    assert len(calls) == 2
    assert list(tmp_path.iterdir()) == []


def test_batches_are_generated_as_they_are_flown(monkeypatch: pytest.MonkeyPatch) -> None:
    """What keeps a large campaign's driver small: the case indices of a batch exist only
    while it is in flight (here: the in-process executor pulls one task per finished one)."""
    from acrv_sim.campaigns.batches import BatchOutput, BatchTask
    from acrv_sim.campaigns.campaign import MAX_RUNS, load_campaign
    from acrv_sim.engines import montecarlo

    campaign = load_campaign(runs=MAX_RUNS, batch_size=7)
    assert campaign.batch_count == -(-MAX_RUNS // 7)
    assert list(campaign.batch_indices(campaign.batch_count - 1)) == list(range(999999, MAX_RUNS))
    pulled: list[int] = []

    def tasks() -> Iterator[BatchTask]:
        for number, indices in enumerate(campaign.batches()):
            pulled.append(number)
            yield BatchTask("", number, tuple(indices))

    flown: list[int] = []

    def fly(task: BatchTask) -> BatchOutput:
        assert len(pulled) == len(flown) + 1  # nothing generated ahead of the flight
        flown.append(task.batch)
        if len(flown) == 3:
            raise KeyboardInterrupt
        return BatchOutput(task.batch, [], 0.0, 0, 0, 0.0)

    monkeypatch.setattr(montecarlo, "fly_batch", fly)
    with pytest.raises(KeyboardInterrupt):
        montecarlo._execute(tasks(), lambda output: None, workers=0, scheduler=None)
    assert flown == [0, 1, 2] and pulled == [0, 1, 2]


@pytest.fixture
def small_disk(tmp_path: Path) -> Iterator[Path]:
    """A 2 MiB tmpfs (root only): a nominal run's bag does not fit."""
    path = tmp_path / "disk"
    path.mkdir()
    if os.geteuid() != 0:
        pytest.skip("mounting a small tmpfs needs root")
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(path)],
                             capture_output=True)  # fmt: skip
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs: {mounted.stderr!r}")
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], check=False)


@pytest.mark.ros
@pytest.mark.slow
def test_a_ros_run_that_fills_the_disk_says_so_in_one_line(small_disk: Path) -> None:
    """The real thing: the recorder's bag fills the disk. One error line (after the run's
    progress lines), exit 1, no empty summary.json, no .repair/ left; the bag's data is kept
    for `./acrv bag repair` once there is space."""
    from support.recorded_run import acrv
    from support.ros import fresh_domain_id

    out = small_disk / "run"
    result = acrv("run", "--out", str(out), "--quiet", "--domain", str(fresh_domain_id()))
    assert_one_line(result.returncode, result.stderr, f"--out: {out}", "no space left on device",
                    "no summary.json", status=1, progress="acrv run: ")  # fmt: skip
    assert not (out / "summary.json").exists()
    assert not list(out.rglob(".repair")) and not list(out.rglob(".summary.json.*"))
    assert (out / "bag" / "bag.mcap").stat().st_size > 0
