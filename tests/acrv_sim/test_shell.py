"""The commands' shell (acrv_sim.commands.shell): what escapes a command becomes one line and an
exit status, a ROS command holds its domain's lock for as long as it runs, and the notebook API's
ROS run is `./acrv run` with the same arguments. Each test has a private lock directory."""

from __future__ import annotations

import argparse
import errno
import signal
from pathlib import Path

import pytest

from acrv_sim import cli
from acrv_sim.commands import shell
from acrv_sim.commands.run import run_arguments
from acrv_sim.engines.domain_lock import try_lock
from acrv_sim.errors import UsageError

DOMAIN = 101  # the top of the range ./acrv accepts; the automatic pick (10..99) never takes it


def _raising(error: BaseException) -> shell.Command:
    def command(args: argparse.Namespace) -> int:
        raise error

    return command


@pytest.mark.parametrize(
    ("error", "status", "line"),
    [
        (UsageError("--opt: 7: must be 1..3"), 2, "acrv: error: --opt: 7: must be 1..3"),
        (
            OSError(errno.ENOSPC, "No space left on device", "/x/summary.json"),
            1,
            "acrv: error: /x/summary.json: no space left on device: the disk is full; free "
            "space and run again",
        ),
        (
            OSError(errno.EROFS, "Read-only file system", "/ro/out"),
            2,
            "acrv: error: /ro/out: read-only file system: expected a writable location",
        ),
        (
            ZeroDivisionError("division by zero"),
            1,
            "acrv: error: internal error: ZeroDivisionError: division by zero (--debug shows where)",
        ),
    ],
)
def test_what_escapes_a_command_is_one_line_and_its_status(
    error: BaseException, status: int, line: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert shell.run(_raising(error), argparse.Namespace()) == status
    captured = capsys.readouterr()
    assert captured.err.splitlines() == [line]
    assert captured.out == ""


def test_ctrl_c_is_130_and_debug_shows_the_traceback() -> None:
    assert shell.run(_raising(KeyboardInterrupt()), argparse.Namespace()) == 130
    with pytest.raises(ZeroDivisionError):
        shell.run(_raising(ZeroDivisionError()), argparse.Namespace(debug=True))


def test_a_signal_exits_with_128_plus_its_number() -> None:
    """The shell convention (POSIX shells report a process killed by signal N as 128 + N)."""
    assert shell.exit_status_for(signal.SIGINT) == 130
    assert shell.exit_status_for(signal.SIGTERM) == 143
    assert shell.exit_status_for(signal.SIGHUP) == 129


def test_the_domain_is_held_while_the_command_runs(private_locks: Path) -> None:
    with shell.domain_held(DOMAIN) as lock:
        assert lock.domain_id == DOMAIN
        assert try_lock(DOMAIN) is None  # another run is refused meanwhile
        with pytest.raises(UsageError, match=rf"^replay --fsw: --domain: {DOMAIN}: in use"):
            with shell.domain_held(DOMAIN, "replay --fsw: "):
                pass
    again = try_lock(DOMAIN)  # released at the end of the block
    assert again is not None
    again.release()


def test_the_domain_is_released_when_the_command_fails(private_locks: Path) -> None:
    with pytest.raises(RuntimeError), shell.domain_held(DOMAIN):
        raise RuntimeError("the flight failed")
    again = try_lock(DOMAIN)
    assert again is not None
    again.release()


def test_the_api_s_ros_run_has_the_arguments_of_acrv_run(tmp_path: Path) -> None:
    """api.fly(engine="ros") runs `./acrv run --quiet --out OUT --config C --seed 3 --set A
    --set B` without an argv: the same Namespace as ./acrv's parser makes of that line."""
    config, out = tmp_path / "c.yaml", tmp_path / "run"
    sets = ["termination.max_time_s=20", "seed=4"]
    argv = ["run", "--quiet", "--out", str(out), "--config", str(config), "--seed", "3"]
    for item in sets:
        argv += ["--set", item]
    parser, handlers = cli.build_parser()
    expected = vars(parser.parse_args(argv))
    assert expected.pop("command") == "run" and expected.pop("debug") is False
    assert vars(run_arguments(out, config=config, overrides=sets, seed=3)) == expected
    assert handlers["run"].__module__ == "acrv_sim.commands.run"
