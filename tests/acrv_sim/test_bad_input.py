"""Bad input gets one clear line on stderr, exit status 2, no traceback, nothing started or written.

Every case of the bad-input issue: configuration files and ``--set`` values of ``./acrv run``
(in-process engine; the configuration is refused before any engine starts), bags given to
``./acrv report`` / ``./acrv replay`` (small synthetic bags written here with rosbags), and
corrupted Monte Carlo batch files under ``--resume``. The commands run in this process through
``acrv_sim.cli.main`` (fast); a few run as real subprocesses too, to see the exact stderr.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from acrv_sim import cli

LONGEST_LINE = 700  # the messages are capped at 600 characters


def run_cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str]:
    code = cli.main(list(argv))
    captured = capsys.readouterr()
    return code, captured.err


def assert_one_clear_line(code: int, err: str, *fragments: str) -> None:
    assert code == 2, err
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err[:2000]
    assert "error:" in lines[0]
    assert len(lines[0]) <= LONGEST_LINE, lines[0][:2000]
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


# -- configuration files and --set ----------------------------------------------------------------

BILLION_LAUGHS = (
    'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n'
    "b: &b [*a,*a,*a,*a,*a,*a,*a,*a,*a]\n"
    "c: &c [*b,*b,*b,*b,*b,*b,*b,*b,*b]\n"
    "d: &d [*c,*c,*c,*c,*c,*c,*c,*c,*c]\n"
    "e: &e [*d,*d,*d,*d,*d,*d,*d,*d,*d]\n"
    "f: &f [*e,*e,*e,*e,*e,*e,*e,*e,*e]\n"
    "vehicle:\n  inertia_kg_m2: *f\n"
)

CONFIG_FILES: dict[str, tuple[bytes, tuple[str, ...]]] = {
    "inertia-nan": (
        b"vehicle:\n  inertia_kg_m2: [[.nan, 0, 0], [0, 12015, 0], [0, 0, 12015]]\n",
        ("vehicle.inertia_kg_m2", "nan", "finite"),
    ),
    "inertia-negative": (
        b"vehicle:\n  inertia_kg_m2: [[-8889, 0, 0], [0, 12015, 0], [0, 0, 12015]]\n",
        ("vehicle.inertia_kg_m2", "-8889", "positive definite"),
    ),
    "inertia-asymmetric": (
        b"vehicle:\n  inertia_kg_m2: [[8889, 500, 0], [0, 12015, 0], [0, 0, 12015]]\n",
        ("vehicle.inertia_kg_m2", "500", "not symmetric"),
    ),
    "inertia-singular": (
        b"vehicle:\n  inertia_kg_m2: [[1, 1, 0], [1, 1, 0], [0, 0, 1]]\n",
        ("vehicle.inertia_kg_m2", "not positive definite"),
    ),
    "delta-inertia-inf": (
        b"vehicle:\n  delta_inertia_kg_m2: [[.inf, 0, 0], [0, 0, 0], [0, 0, 0]]\n",
        ("vehicle.delta_inertia_kg_m2", "inf", "finite"),
    ),
    "mass-nan": (b"vehicle:\n  mass_kg: .nan\n", ("vehicle.mass_kg", "nan", "finite")),
    "wind-inf": (
        b"environment:\n  wind_ned_m_s: [0, -.inf, 0]\n",
        ("environment.wind_ned_m_s", "inf", "finite"),
    ),
    "latitude-out-of-range": (
        b"target:\n  latitude_deg: 95\n",
        ("target.latitude_deg", "95", "[-90, 90]"),
    ),
    "billion-laughs": (BILLION_LAUGHS.encode(), ("config.yaml", "aliases", "not allowed")),
    "binary": (bytes(range(256)) * 4, ("config.yaml", "not a UTF-8 text file")),
    "nul-bytes": (b"vehicle:\n  mass_kg: 5\x00900\n", ("config.yaml", "not valid YAML")),
    "not-yaml": (b"vehicle: [1\n", ("config.yaml", "not valid YAML", "line")),
    "empty": (b"", ("config.yaml", "empty file", "mapping")),
    "only-a-comment": (b"# nothing\n", ("config.yaml", "empty file", "mapping")),
    "false": (b"false\n", ("config.yaml", "False", "mapping")),
    "list": (b"[]\n", ("config.yaml", "[]", "mapping")),
    "scalar": (b"42\n", ("config.yaml", "42", "mapping")),
    "deeply-nested": (b"vehicle: " + b"[" * 5000 + b"]" * 5000 + b"\n", ("config.yaml",)),
    "section-not-a-mapping": (b"vehicle: 5\n", ("vehicle", "5", "mapping")),
    "long-unknown-value": (
        b"vehicle:\n  mass_kgs: '" + b"x" * 100_000 + b"'\n",
        ("vehicle.mass_kgs", "unknown key", "..."),
    ),
    "fsw-nan": (
        b"flight_software:\n  attitude_controller:\n    epsilon: .nan\n",
        ("flight_software.attitude_controller.epsilon", "nan", "finite"),
    ),
}


@pytest.mark.parametrize("case", sorted(CONFIG_FILES))
def test_bad_config_file_is_one_line_and_nothing_is_written(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    content, fragments = CONFIG_FILES[case]
    config = tmp_path / "config.yaml"
    config.write_bytes(content)
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "run"
    code, err = run_cli(
        capsys,
        "run",
        "--engine",
        "inprocess",
        "--quiet",
        "--config",
        str(config),
        "--out",
        str(out),
    )
    assert_one_clear_line(code, err, *fragments)
    assert not out.exists() and not (tmp_path / "runs").exists()


def test_a_directory_or_missing_file_as_config(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for path, fragment in ((tmp_path, "is a directory"), (tmp_path / "nope.yaml", "not found")):
        code, err = run_cli(capsys, "params", "--config", str(path))
        assert_one_clear_line(code, err, str(path), fragment)


SET_VALUES: dict[str, tuple[str, tuple[str, ...]]] = {
    "unclosed-list": (
        "flight_software.attitude_controller.epsilon=[1",
        ("flight_software.attitude_controller.epsilon", "'[1'", "not a YAML value"),
    ),
    "fsw-inf": (
        "flight_software.attitude_controller.epsilon=.inf",
        ("flight_software.attitude_controller.epsilon", "inf", "finite"),
    ),
    "alias": ("vehicle.mass_kg=*a", ("vehicle.mass_kg", "aliases")),
    "anchor": ("vehicle.mass_kg=&a 5", ("vehicle.mass_kg", "anchors")),
    "mass-inf": ("vehicle.mass_kg=.inf", ("vehicle.mass_kg", "inf", "finite")),
    "mass-nan-word": ("vehicle.mass_kg=nan", ("vehicle.mass_kg", "'nan'", "finite number")),
    "mass-negative-exponent-form": (
        "vehicle.mass_kg=-2.5e+3",
        ("vehicle.mass_kg", "-2500.0", "> 0"),
    ),
    "inertia-nan": (
        "vehicle.inertia_kg_m2=[[.nan,0,0],[0,1,0],[0,0,1]]",
        ("vehicle.inertia_kg_m2", "nan"),
    ),
    "rate-too-high": ("rates.plant_hz=1e300", ("rates.plant_hz", "1e+300", "<= 10000")),
    "no-equals": ("vehicle.mass_kg", ("vehicle.mass_kg", "key=value")),
    "long-value": (
        "vehicle.mass_kg=" + "9" * 5000 + "x",
        ("vehicle.mass_kg", "...", "finite number"),
    ),
}


@pytest.mark.parametrize("case", sorted(SET_VALUES))
def test_bad_set_value_is_one_line_and_nothing_is_written(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    setting, fragments = SET_VALUES[case]
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "run"
    code, err = run_cli(
        capsys, "run", "--engine", "inprocess", "--quiet", "--set", setting, "--out", str(out)
    )
    assert_one_clear_line(code, err, *fragments)
    assert not out.exists() and not (tmp_path / "runs").exists()


@pytest.mark.parametrize("text", ["1e30", "1E-3", "-2.5e+3", ".5", "5.9e3"])
def test_float_spellings_are_numbers_in_set(text: str) -> None:
    from acrv_sim.run_config import load_run_config

    value = float(text)
    if value > 0:
        config = load_run_config(None, [f"vehicle.mass_kg={text}"])
        assert config.scenario["vehicle"]["mass_kg"] == value
    config = load_run_config(None, [f"vehicle.aero.lift_coefficient={text}"])
    assert config.scenario["vehicle"]["aero"]["lift_coefficient"] == value
    eps = abs(value) if abs(value) < 1 else 0.005
    config = load_run_config(None, [f"flight_software.attitude_controller.epsilon={eps!r}"])
    assert config.flight_software["attitude_controller"]["epsilon"] == eps


def test_float_spelling_in_a_config_file(tmp_path: Path) -> None:
    from acrv_sim.run_config import load_run_config

    path = tmp_path / "c.yaml"
    path.write_text(
        "vehicle:\n  mass_kg: 5.9e3\nflight_software:\n  attitude_controller:\n    epsilon: 5e-3\n"
    )
    config = load_run_config(path)
    assert config.scenario["vehicle"]["mass_kg"] == 5900.0
    assert config.flight_software["attitude_controller"]["epsilon"] == 0.005


def _subprocess_cli(*argv: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "acrv_sim.cli", *argv],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )


def test_real_process_stderr_for_a_binary_config_and_an_alias_bomb(tmp_path: Path) -> None:
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(bytes(range(256)))
    bomb = tmp_path / "bomb.yaml"
    bomb.write_text(BILLION_LAUGHS)
    for path, fragment in ((binary, "not a UTF-8"), (bomb, "aliases")):
        result = _subprocess_cli(
            "run", "--engine", "inprocess", "--config", str(path), "--out", "r", cwd=tmp_path
        )
        assert_one_clear_line(result.returncode, result.stderr, str(path), fragment)
        assert result.stdout == ""
        assert not (tmp_path / "r").exists()
