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
from typing import Any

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
    "propellant-shares-per-tank": (
        b"vehicle:\n  propellant:\n    model: tanks\n    tank_load_shares: [1, 2]\n",
        ("vehicle.propellant.tank_load_shares", "[1.0, 2.0]", "one share per tank"),
    ),
    "propellant-heavier-than-vehicle": (
        b"vehicle:\n  propellant:\n    model: tanks\n    loaded_kg: 6000\n",
        ("vehicle.propellant.loaded_kg", "6000.0", "less than vehicle.mass_kg"),
    ),
    "propellant-tank-nan": (
        b"vehicle:\n  propellant:\n    tank_positions_m: [[0.5, 1, .nan]]\n",
        ("vehicle.propellant.tank_positions_m", "nan", "finite"),
    ),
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
    "onset-fraction-above-one": (
        "flight_software.itae.onset_fraction=1.5",
        ("flight_software.itae", "onset_fraction = 1.5", "(0, 1]"),
    ),
    "feedforward-bound-not-positive": (
        "flight_software.attitude_controller.reference_acceleration_torque_limit_n_m=[400, 0, 200]",
        ("reference_acceleration_torque_limit_n_m", "> 0"),
    ),
    "trim-offset-time-constant-negative": (
        "flight_software.reference.trim_offset_time_constant_s=-10",
        ("flight_software.reference", "trim_offset_time_constant_s = -10.0", ">= 0"),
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
    "delay-of-two-frames": (
        "rates.actuation_delay_ticks=2",
        ("rates.actuation_delay_ticks", "2", "an integer in [0, 1]"),
    ),
    "mass-absurd": ("vehicle.mass_kg=1e30", ("vehicle.mass_kg", "1e+30", "<= 1e+06")),
    "propellant-model-unknown": (
        "vehicle.propellant.model=full",
        ("vehicle.propellant.model", "'full'", "'fixed', 'tanks'"),
    ),
    "speed-absurd": ("initial.speed_m_s=3e8", ("initial.speed_m_s", "300000000.0", "[0, 100000]")),
    "no-equals": ("vehicle.mass_kg", ("vehicle.mass_kg", "key=value")),
    "aero-model-unknown": (
        "vehicle.aero.model=apolo",
        ("vehicle.aero.model", "'apolo'", "'apollo'", "'newtonian'"),
    ),
    "atmosphere-unknown": (
        "environment.atmosphere=msis00",
        ("environment.atmosphere", "'msis00'", "'nrlmsis'"),
    ),
    "date-not-a-date": (
        "environment.date_utc=2026-13-01T00:00:00",
        ("environment.date_utc", "2026-13-01T00:00:00", "ISO 8601"),
    ),
    "date-a-number": ("environment.date_utc=2026", ("environment.date_utc", "2026", "a string")),
    "date-out-of-range": (
        "environment.date_utc=1800-01-01T00:00:00",
        ("environment.date_utc", "1800-01-01", "year 1950-2100"),
    ),
    "f107-too-low": ("environment.f107_sfu=10", ("environment.f107_sfu", "10", "[50, 400]")),
    "f107a-nan": ("environment.f107a_sfu=.nan", ("environment.f107a_sfu", "nan", "finite")),
    "ap-negative": ("environment.ap=-1", ("environment.ap", "-1", "[0, 400]")),
    "wind-model-unknown": (
        "environment.wind.model=hwm93",
        ("environment.wind.model", "'hwm93'", "'profile'"),
    ),
    "wind-section-as-value": ("environment.wind=profile", ("environment.wind", "a section")),
    "navigation-mode-unknown": (
        "flight_software.navigation.mode=kalman",
        ("flight_software.navigation", "'kalman'", "'truth', 'ins_gnss'"),
    ),
    "navigation-output-smoothing-negative": (
        "flight_software.navigation.output_smoothing_time_s=-1",
        ("flight_software.navigation", "output_smoothing_time_s", "-1", "[0, 100]"),
    ),
    "navigation-output-smoothing-nan": (
        "flight_software.navigation.output_smoothing_time_s=.nan",
        ("flight_software.navigation", "output_smoothing_time_s", "nan"),
    ),
    "trim-aero-schedule-one-list": (
        "flight_software.guidance.trim_aero_schedule_mach=[0.5,2.0]",
        ("flight_software.guidance", "trim_aero_schedule_mach", "same number (>= 2)"),
    ),
    "range-out-of-reach-load-limit-below-the-barrier": (
        "flight_software.guidance.range_out_of_reach_load_limit_g=3.0",
        (
            "flight_software.guidance",
            "range_out_of_reach_load_limit_g",
            "3.0",
            ">= predictor_load_limit_g",
        ),
    ),
    "gnss-rate-zero": ("sensors.gnss.rate_hz=0", ("sensors.gnss.rate_hz", "0", "> 0")),
    "imu-noise-negative": (
        "sensors.imu.gyro_random_walk_rad_sqrt_s=-1e-5",
        ("sensors.imu.gyro_random_walk_rad_sqrt_s", "-1e-05", "in [0, 1]"),
    ),
    "long-value": (
        "vehicle.mass_kg=" + "9" * 5000 + "x",
        ("vehicle.mass_kg", "...", "finite number"),
    ),
}


RUN_INPUTS = [("config", case) for case in sorted(CONFIG_FILES)] + [
    ("set", case) for case in sorted(SET_VALUES)
]


@pytest.mark.parametrize(("source", "case"), RUN_INPUTS, ids=[f"{s}-{c}" for s, c in RUN_INPUTS])
def test_bad_run_input_is_one_line_and_nothing_is_written(
    source: str,
    case: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A bad configuration file (`--config`) or `--set` value of `./acrv run`."""
    if source == "config":
        content, fragments = CONFIG_FILES[case]
        config = tmp_path / "config.yaml"
        config.write_bytes(content)
        bad_input = ["--config", str(config)]
    else:
        setting, fragments = SET_VALUES[case]
        bad_input = ["--set", setting]
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "run"
    code, err = run_cli(
        capsys, "run", "--engine", "inprocess", "--quiet", *bad_input, "--out", str(out)
    )
    assert_one_clear_line(code, err, *fragments)
    assert not out.exists() and not (tmp_path / "runs").exists()


@pytest.mark.parametrize("text", ["1e5", "1E-3", "-2.5e+3", ".5", "5.9e3"])
def test_float_spellings_are_numbers_in_set(text: str) -> None:
    from acrv_sim.config.run_config import load_run_config

    value = float(text)
    if value > 0:
        # fixed mass properties: any positive mass (tanks need more than their propellant)
        config = load_run_config(
            None, [f"vehicle.mass_kg={text}", "vehicle.propellant.model=fixed"]
        )
        assert config.scenario.vehicle.mass_kg == value
    config = load_run_config(None, [f"initial.altitude_m={text}"])
    assert config.scenario.initial.altitude_m == value
    eps = abs(value) if abs(value) < 1 else 0.005
    config = load_run_config(None, [f"flight_software.attitude_controller.epsilon={eps!r}"])
    assert config.flight_software["attitude_controller"]["epsilon"] == eps


def test_float_spelling_in_a_config_file(tmp_path: Path) -> None:
    from acrv_sim.config.run_config import load_run_config

    path = tmp_path / "c.yaml"
    path.write_text(
        "vehicle:\n  mass_kg: 5.9e3\nflight_software:\n  attitude_controller:\n    epsilon: 5e-3\n"
    )
    config = load_run_config(path)
    assert config.scenario.vehicle.mass_kg == 5900.0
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


def test_real_process_stderr_for_an_alias_bomb(tmp_path: Path) -> None:
    bomb = tmp_path / "bomb.yaml"
    bomb.write_text(BILLION_LAUGHS)
    result = _subprocess_cli(
        "run", "--engine", "inprocess", "--config", str(bomb), "--out", "r", cwd=tmp_path
    )
    assert_one_clear_line(result.returncode, result.stderr, str(bomb), "aliases")
    assert result.stdout == ""
    assert not (tmp_path / "r").exists()


# -- bags for ./acrv report and ./acrv replay ------------------------------------------------------


def _write_bag(path: Path, topic: str, msgtype: str, payloads: list[bytes]) -> Path:
    """A rosbag2 v9 MCAP bag with one topic whose messages are the given CDR bytes."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    from acrv_sim.recording.bag import make_typestore

    store = make_typestore()
    if msgtype not in store.types:
        from rosbags.typesys import get_types_from_msg

        store.register(get_types_from_msg("string data\n", msgtype))
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    connection = writer.add_connection(topic, msgtype, typestore=store)
    for i, data in enumerate(payloads):
        writer.write(connection, 1_000_000 * (i + 1), data)
    writer.close()
    return path


def _string_cdr(text: str) -> bytes:
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    message = store.types["std_msgs/msg/String"](data=text)
    return bytes(store.serialize_cdr(message, "std_msgs/msg/String"))


def _chatter(path: Path) -> Path:
    return _write_bag(path, "/chatter", "std_msgs/msg/String", [_string_cdr("hello")] * 50)


def _mcap_of(bag: Path) -> Path:
    return next(bag.glob("*.mcap"))


def bag_foreign(path: Path) -> Path:
    return _chatter(path)


def bag_truncated(path: Path) -> Path:
    mcap = _mcap_of(_chatter(path))
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    return path


def bag_empty_mcap(path: Path) -> Path:
    _mcap_of(_chatter(path)).write_bytes(b"")
    return path


def bag_random_bytes(path: Path) -> Path:
    mcap = _mcap_of(_chatter(path))
    mcap.write_bytes(bytes((i * 7919 + 13) % 256 for i in range(mcap.stat().st_size)))
    return path


def bag_missing_mcap(path: Path) -> Path:
    _mcap_of(_chatter(path)).unlink()
    return path


def bag_garbage_metadata(path: Path) -> Path:
    (_chatter(path) / "metadata.yaml").write_bytes(bytes(range(256)))
    return path


def bag_wrong_type_on_acrv_topic(path: Path) -> Path:
    return _write_bag(path, "/acrv/plant/state", "std_msgs/msg/String", [_string_cdr("x")] * 3)


def bag_corrupt_cdr(path: Path) -> Path:
    return _write_bag(
        path, "/acrv/plant/state", "acrv_msgs/msg/VehicleState", [b"\x00\x01\x00\x00garbage"]
    )


BAGS = {
    "foreign": (bag_foreign, ("/chatter", "std_msgs/msg/String")),
    "truncated": (bag_truncated, ("truncated", "./acrv bag repair")),
    "empty-mcap": (bag_empty_mcap, ("not a readable rosbag2 MCAP bag", "empty")),
    "random-bytes": (bag_random_bytes, ("not a readable rosbag2 MCAP bag",)),
    "missing-mcap": (bag_missing_mcap, ("not a readable rosbag2 MCAP bag", "missing")),
    "garbage-metadata": (bag_garbage_metadata, ("not a readable rosbag2 MCAP bag",)),
    "wrong-type": (bag_wrong_type_on_acrv_topic, ("/acrv/plant/state", "std_msgs/msg/String")),
}
REPORT_ONLY = {
    "corrupt-cdr": (bag_corrupt_cdr, ("/acrv/plant/state", "message 0", "cannot be decoded")),
}


@pytest.mark.parametrize("case", sorted({**BAGS, **REPORT_ONLY}))
def test_report_of_a_bad_bag_is_one_line(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    make, fragments = {**BAGS, **REPORT_ONLY}[case]
    bag = make(tmp_path / "bag")
    out = tmp_path / "report"
    code, err = run_cli(capsys, "report", str(bag), "--out", str(out))
    assert_one_clear_line(code, err, str(bag), *fragments)
    assert not out.exists()


@pytest.mark.parametrize("case", sorted(BAGS))
def test_replay_of_a_bad_bag_is_one_line(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    make, fragments = BAGS[case]
    bag = make(tmp_path / "bag")
    code, err = run_cli(capsys, "replay", str(bag), "--rate", "0", "--domain", "0", "--quiet")
    if case in ("foreign", "wrong-type"):  # refused by type, before any DDS participant
        fragments = (*fragments, "unknown message type")
    else:
        fragments = (str(bag), *fragments)
    assert_one_clear_line(code, err, *fragments)


def test_report_of_a_run_directory_with_a_bad_summary_or_config(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = tmp_path / "run"
    run.mkdir()
    bag_corrupt_cdr(run / "bag")
    for name, content in (("config.yaml", BILLION_LAUGHS), ("summary.json", "{not json")):
        (run / name).write_text(content)
    code, err = run_cli(capsys, "report", str(run))
    assert_one_clear_line(code, err, "bag")
    assert not (run / "report").exists()


def test_replay_never_imports_a_package_named_by_the_bag(tmp_path: Path) -> None:
    """A crafted bag naming `evilpkg/msg/Boom` must not import ./evilpkg/msg.py."""
    package = tmp_path / "evilpkg"
    package.mkdir()
    (package / "__init__.py").write_text("")
    marker = tmp_path / "pwned"
    (package / "msg.py").write_text(
        f"from pathlib import Path\nPath({str(marker)!r}).write_text('ran')\nclass Boom: pass\n"
    )
    bag = _write_bag(tmp_path / "bag", "/boom", "evilpkg/msg/Boom", [_string_cdr("x")])
    result = _subprocess_cli("replay", str(bag), "--rate", "0", "--domain", "0", cwd=tmp_path)
    assert_one_clear_line(
        result.returncode, result.stderr, "/boom", "unknown message type evilpkg/msg/Boom"
    )
    assert not marker.exists()


def test_replay_allow_list_names_only_types_we_record() -> None:
    from acrv_gnc.topics import ALL_TOPIC_TYPES
    from acrv_sim.recording.replay import KNOWN_MESSAGE_TYPES, ReplayError, resolve_message_class

    assert set(ALL_TOPIC_TYPES.values()) <= set(KNOWN_MESSAGE_TYPES)
    assert all(
        module in ("acrv_msgs.msg", "rosgraph_msgs.msg", "sensor_msgs.msg", "geometry_msgs.msg")
        for module, _ in KNOWN_MESSAGE_TYPES.values()
    )
    for msgtype in ("os/msg/system", "std_msgs/msg/String", "acrv_msgs/msg/Nothing", "x"):
        with pytest.raises(ReplayError, match="unknown message type"):
            resolve_message_class("/t", msgtype)


# -- Monte Carlo batch files under --resume --------------------------------------------------------


@pytest.fixture(scope="module")
def flown_campaign(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[dict]]:
    from acrv_sim.campaigns.campaign import load_campaign
    from acrv_sim.engines.montecarlo import run_campaign

    out = tmp_path_factory.mktemp("mc") / "campaign"
    campaign = load_campaign(None, ["termination.max_time_s=2"], runs=4, seed=3, batch_size=2)
    result = run_campaign(campaign, out, workers=0, show_progress=False, report=False)
    return out, result.table.to_pylist()


def _rewrite(path: Path, edit: Any, *, checksum: str = "keep") -> None:
    """Rewrite a batch file with edited rows; checksum 'keep' (old one), 'fresh' or 'none'."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from acrv_sim.campaigns.batches import BATCH_CHECKSUM_KEY, batch_checksum

    table = pq.read_table(path)
    metadata = table.schema.metadata or {}
    rows = table.to_pylist()
    edit(rows)
    new = pa.Table.from_pylist(rows, schema=table.schema.remove_metadata())
    if checksum == "keep":
        new = new.replace_schema_metadata(metadata)
    elif checksum == "fresh":
        new = new.replace_schema_metadata({BATCH_CHECKSUM_KEY: batch_checksum(new).encode()})
    pq.write_table(new, path)


def _flip_downrange(rows: list[dict]) -> None:
    rows[0]["downrange_error_km"] = -1.19e181


def _wrong_seed(rows: list[dict]) -> None:
    rows[1]["seed"] = rows[1]["seed"] + 1


def _wrong_draw(rows: list[dict]) -> None:
    rows[0]["entry_speed_m_s"] = rows[0]["entry_speed_m_s"] + 1.0


def _nothing(rows: list[dict]) -> None:
    pass


BATCH_CORRUPTIONS = {
    "flipped-float": (lambda p: _rewrite(p, _flip_downrange), "checksum mismatch"),
    "no-checksum": (lambda p: _rewrite(p, _nothing, checksum="none"), "no checksum"),
    "wrong-seed-fresh-checksum": (
        lambda p: _rewrite(p, _wrong_seed, checksum="fresh"),
        "the campaign's is",
    ),
    "wrong-draw-fresh-checksum": (
        lambda p: _rewrite(p, _wrong_draw, checksum="fresh"),
        "entry_speed_m_s",
    ),
    "truncated-file": (lambda p: p.write_bytes(p.read_bytes()[:100]), "unreadable"),
}


@pytest.mark.parametrize("case", sorted(BATCH_CORRUPTIONS))
def test_resume_reflies_a_corrupted_batch_and_says_so(
    case: str,
    flown_campaign: tuple[Path, list[dict]],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    import math
    import shutil

    from acrv_sim.campaigns.batches import batch_path
    from acrv_sim.campaigns.campaign import load_campaign_dir
    from acrv_sim.engines.montecarlo import run_campaign

    source, original = flown_campaign
    out = tmp_path / "campaign"
    shutil.copytree(source, out)
    corrupt, fragment = BATCH_CORRUPTIONS[case]
    corrupt(batch_path(out, 1))
    capsys.readouterr()
    resumed = run_campaign(
        load_campaign_dir(out), out, workers=0, resume=True, show_progress=False, report=False
    )
    err = capsys.readouterr().err
    assert resumed.timing["batches_flown"] == 1, err
    assert str(batch_path(out, 1)) in err and fragment in err and "again" in err, err

    def same(rows: list[dict]) -> list[dict]:
        return [
            {k: "nan" if isinstance(v, float) and math.isnan(v) else v for k, v in r.items()}
            for r in rows
        ]

    assert same(resumed.table.to_pylist()) == same(original)
    assert all(abs(r["downrange_error_km"]) < 1e4 for r in resumed.table.to_pylist())


def test_resume_keeps_intact_batches(
    flown_campaign: tuple[Path, list[dict]], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import shutil

    from acrv_sim.campaigns.campaign import load_campaign_dir
    from acrv_sim.engines.montecarlo import run_campaign

    source, _ = flown_campaign
    out = tmp_path / "campaign"
    shutil.copytree(source, out)
    capsys.readouterr()
    resumed = run_campaign(
        load_campaign_dir(out), out, workers=0, resume=True, show_progress=False, report=False
    )
    assert resumed.timing["batches_flown"] == 0
    assert "warning" not in capsys.readouterr().err


@pytest.mark.parametrize("case", sorted(BAGS))
def test_cheap_bag_check_refuses_every_bad_bag(case: str, tmp_path: Path) -> None:
    from acrv_sim.recording.flight_log import BagReadError, check_flight_bag

    make, _ = BAGS[case]
    with pytest.raises(BagReadError, match="bag "):
        check_flight_bag(make(tmp_path / "bag"))


def test_fsw_replay_of_a_truncated_bag_starts_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = bag_truncated(tmp_path / "bag")
    out = tmp_path / "fsw"
    code, err = run_cli(capsys, "replay", str(bag), "--fsw", "--out", str(out))
    assert_one_clear_line(code, err, str(bag), "truncated")
    assert not out.exists()


CAMPAIGN_DISPERSIONS: dict[str, tuple[str, tuple[str, ...]]] = {
    "space-weather-range-reversed": (
        "space_weather:\n    f107a_range_sfu: [200, 70]\n",
        ("dispersions.space_weather.f107a_range_sfu", "[200, 70]", "low <= high"),
    ),
    "space-weather-day-range-too-wide": (
        "space_weather:\n    day_offset_range_days: [-400, 0]\n",
        ("dispersions.space_weather.day_offset_range_days", "-400", "-366"),
    ),
    "space-weather-ap-median-negative": (
        "space_weather:\n    ap_median: -3\n",
        ("dispersions.space_weather.ap_median", "-3", ">= 0"),
    ),
    "space-weather-unknown-key": (
        "space_weather:\n    kp: 3\n",
        ("dispersions.space_weather.kp", "unknown key"),
    ),
    "wind-sigma-scale-nan": (
        "wind:\n    sigma_scale: .nan\n",
        ("dispersions.wind.sigma_scale", "nan", ">= 0"),
    ),
    "small-scale-density-lengths": (
        "atmosphere_small_scale:\n    sigma_fractions: [0.01]\n",
        ("dispersions.atmosphere_small_scale", "equal length"),
    ),
}


@pytest.mark.parametrize("case", sorted(CAMPAIGN_DISPERSIONS))
def test_bad_environment_dispersion_is_one_line_and_nothing_is_written(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text, fragments = CAMPAIGN_DISPERSIONS[case]
    campaign = tmp_path / "campaign.yaml"
    campaign.write_text("dispersions:\n  " + text)
    out = tmp_path / "mc"
    code, err = run_cli(capsys, "montecarlo", "--config", str(campaign), "--out", str(out))
    assert_one_clear_line(code, err, *fragments)
    assert not out.exists()


def test_campaign_file_with_yaml_aliases_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    campaign = tmp_path / "campaign.yaml"
    campaign.write_bytes(BILLION_LAUGHS.encode())
    out = tmp_path / "mc"
    code, err = run_cli(capsys, "montecarlo", "--config", str(campaign), "--out", str(out))
    assert_one_clear_line(code, err, str(campaign), "aliases")
    assert not out.exists()


@pytest.mark.parametrize(
    ("group", "fragments"),
    [
        ("aero_database:\n  ca_sigmas: -1.0\n", ("dispersions.aero_database.ca_sigmas", ">= 0")),
        ("aero_database:\n  cx_sigmas: 1.0\n", ("dispersions.aero_database.cx_sigmas", "unknown")),
    ],
    ids=["negative", "unknown-key"],
)
def test_bad_aero_database_dispersion_is_one_line(
    group: str, fragments: tuple[str, ...], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    campaign = tmp_path / "campaign.yaml"
    campaign.write_text(
        "dispersions:\n" + "".join("  " + line + "\n" for line in group.splitlines())
    )
    out = tmp_path / "mc"
    code, err = run_cli(capsys, "montecarlo", "--config", str(campaign), "--out", str(out))
    assert_one_clear_line(code, err, *fragments)
    assert not out.exists()


def _closed_port() -> int:
    import socket

    with socket.socket() as probe:  # a port nothing listens on: bound, never listening
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


@pytest.mark.parametrize("address", ["nohost", "tcp://h:99999", "udp://h:1", "closed"])
def test_a_bad_scheduler_address_is_one_line_and_nothing_is_written(
    address: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    if address == "closed":
        address = f"tcp://127.0.0.1:{_closed_port()}"
    out = tmp_path / "mc"
    code, err = run_cli(
        capsys, "montecarlo", "--runs", "2", "--scheduler", address, "--out", str(out)
    )
    assert_one_clear_line(code, err, f"--scheduler: {address}", "Dask scheduler")
    assert not out.exists()


def test_an_unexpected_error_is_one_line_unless_debug(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def broken(args: object) -> int:
        raise RuntimeError("boom")

    parser, handlers = cli.build_parser()
    monkeypatch.setattr(cli, "build_parser", lambda: (parser, {**handlers, "report": broken}))
    code = cli.main(["report", "x"])
    err = capsys.readouterr().err
    assert code == 1 and "Traceback" not in err
    assert err.strip() == "acrv: error: internal error: RuntimeError: boom (--debug shows where)"
    with pytest.raises(RuntimeError, match="boom"):
        cli.main(["--debug", "report", "x"])
