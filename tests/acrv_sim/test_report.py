"""`./acrv report`: every figure of the list is a real, non-blank PNG that draws the recorded series;
report.md carries the summary."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from acrv_sim.recording.report import FIGURES, format_value, hold_at, summary_table, wrap_rad
from support.recorded_run import acrv, short_run

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
EXPECTED_STEMS = {
    "fig02_quaternion_errors",
    "fig03_rate_error_wx",
    "fig04_torque_mx",
    "fig05_altitude",
    "fig06_ground_track",
    "fig08_q1_tracking",
    "fig09_wx_tracking",
    "fig10_alpha_beta_errors",
    "fig11_bank_angle",
    "loads_vs_limits",
    "navigation_errors",
    "rcs_firings",
    "environment",
}
#: drawn only from a bag with the sensor topics (navigation mode ins_gnss)
SENSOR_STEM = "sensors"


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    run = short_run(tmp_path_factory)
    result = acrv("report", str(run))
    assert result.returncode == 0, result.stderr[-3000:]
    return run / "report"


def test_every_listed_figure_is_written(report_dir: Path) -> None:
    """Every figure of a bag of a truth-navigation run: all but the sensors figure, which a bag
    without sensor topics cannot draw (the sensor mode's report: tests/acrv_sim/test_sensor_topics.py)."""
    assert {spec.stem for spec in FIGURES} == EXPECTED_STEMS | {SENSOR_STEM}
    assert {p.stem for p in report_dir.glob("*.png")} == EXPECTED_STEMS
    assert f"]({SENSOR_STEM}.png)" not in (report_dir / "report.md").read_text()


@pytest.mark.parametrize("stem", sorted(EXPECTED_STEMS))
def test_figure_is_a_valid_non_blank_png(report_dir: Path, stem: str) -> None:
    import matplotlib.image

    path = report_dir / f"{stem}.png"
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    pixels = matplotlib.image.imread(path)
    assert pixels.ndim == 3 and pixels.shape[0] > 400 and pixels.shape[1] > 800
    gray = pixels[..., :3].mean(axis=2)
    assert gray.var() > 1e-3  # not a blank canvas
    # drawn data: a good share of pixels is neither white background nor black text
    coloured = np.mean(np.ptp(pixels[..., :3], axis=2) > 0.2)
    assert coloured > 0.0005, f"{stem}: almost no coloured (data) pixels"


def test_report_md_embeds_figures_and_the_summary(report_dir: Path) -> None:
    text = (report_dir / "report.md").read_text()
    for stem in EXPECTED_STEMS:
        assert f"]({stem}.png)" in text
    summary = json.loads((report_dir.parent / "summary.json").read_text())
    rows = dict(re.findall(r"^\| (\w+) \| (.*) \|$", text, flags=re.MULTILINE))
    assert set(summary) <= set(rows)
    for key, value in summary.items():
        assert rows[key] == format_value(value), key
    assert "Source: summary.json" in text


def test_report_without_summary_json_computes_it_from_the_bag(
    report_dir: Path, tmp_path: Path
) -> None:
    run = report_dir.parent
    copy = tmp_path / "run"
    copy.mkdir()
    shutil.copytree(run / "bag", copy / "bag")
    shutil.copy(run / "config.yaml", copy / "config.yaml")
    result = acrv("report", str(copy / "bag"), "--out", str(tmp_path / "out"))
    assert result.returncode == 0, result.stderr[-3000:]
    text = (tmp_path / "out" / "report.md").read_text()
    recorded = json.loads((run / "summary.json").read_text())
    rows = dict(re.findall(r"^\| (\w+) \| (.*) \|$", text, flags=re.MULTILINE))
    assert "computed from the bag" in text
    for key in ("peak_load_factor_g", "heat_load_mj_m2", "propellant_kg", "thruster_firings"):
        assert rows[key] == format_value(recorded[key]), key


def test_report_of_a_missing_bag_is_a_clear_error(tmp_path: Path) -> None:
    result = acrv("report", str(tmp_path))
    assert result.returncode == 2
    assert "no rosbag2 bag" in result.stderr


def test_helpers() -> None:
    assert summary_table({"a": 1.23456789, "b": True}).splitlines()[2:] == [
        "| a | 1.23457 |",
        "| b | True |",
    ]
    assert np.allclose(wrap_rad([np.pi + 0.1, -np.pi - 0.1]), [-np.pi + 0.1, np.pi - 0.1])
    held = hold_at(np.array([0.0, 0.5, 1.0, 1.7]), np.array([0.0, 1.0]), np.array([10.0, 20.0]))
    assert held.tolist() == [10.0, 10.0, 20.0, 20.0]


# -- Foxglove layout ------------------------------------------------------------------------------

LAYOUT = Path(__file__).resolve().parents[2] / "ros2_ws/src/acrv_sim/config/foxglove_layout.json"


def _resolve_path(message: object, path: str) -> object:
    """Follow a Foxglove message path ('torque.x', 'quaternion_error[1]') on a message."""
    value = message
    for part in path.split("."):
        name, _, index = part.partition("[")
        value = getattr(value, name)
        if index:
            value = list(value)[int(index.rstrip("]"))]
    return value


def _panels(node: object) -> list[str]:
    if isinstance(node, str):
        return [node]
    assert isinstance(node, dict) and node["direction"] in ("row", "column")
    return _panels(node["first"]) + _panels(node["second"])


def test_foxglove_layout_names_existing_topics_and_fields() -> None:
    from acrv_gnc.message_types import message_class_for
    from acrv_gnc.topics import TOPIC_TYPES
    from acrv_sim.recording.viz import VIZ_TOPICS

    layout = json.loads(LAYOUT.read_text())
    panels = layout["configById"]
    assert sorted(_panels(layout["layout"])) == sorted(panels)
    plotted = []
    for panel_id, config in panels.items():
        if panel_id.startswith("RawMessages!"):
            assert config["topicPath"] in TOPIC_TYPES
            continue
        if panel_id.startswith(("map!", "3D!")):  # the derived pictures (recording.viz)
            assert set(config.get("topics", config.get("topicColors", {}))) <= set(VIZ_TOPICS)
            continue
        assert panel_id.startswith("Plot!")
        for entry in config["paths"]:
            topic, _, field = entry["value"].partition(".")
            message = message_class_for(TOPIC_TYPES[topic])()
            assert isinstance(_resolve_path(message, field), float), entry["value"]
            plotted.append(entry["value"])
    for wanted in (
        "/acrv/plant/state.altitude_m",
        "/acrv/plant/state.load_factor_g",
        "/acrv/plant/state.bank_angle_rad",
        "/acrv/guidance/command.bank_angle_rad",
        "/acrv/attitude/torque_command.quaternion_error[0]",
        "/acrv/attitude/torque_command.torque.x",
    ):
        assert wanted in plotted


def test_figures_plot_what_the_bag_holds(
    report_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Altitude (Fig. 5), q1 (Fig. 8) and w_x (Fig. 9) tracking draw exactly the recorded series,
    read here from the bag with rosbags' own CDR deserializer (not the project's codec)."""
    from acrv_gnc.topics import ATTITUDE_REFERENCE, PLANT_STATE
    from acrv_sim.recording import report
    from acrv_sim.recording.bag import read_messages
    from acrv_sim.recording.flight_log import load_flight_log

    drawn: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    finish = report._finish

    def capture(fig: Any, axes: Any, path: Path, *args: Any, **kwargs: Any) -> Any:
        drawn[Path(path).stem] = [(ln.get_xdata(), ln.get_ydata()) for ln in axes[0].lines]
        return finish(fig, axes, path, *args, **kwargs)

    monkeypatch.setattr(report, "_finish", capture)
    run = report_dir.parent
    log = load_flight_log(run)
    report.fig_altitude(log, None, tmp_path / "altitude.png")
    report.fig_q1_tracking(log, tmp_path / "q1.png")
    report.fig_wx_tracking(log, tmp_path / "wx.png")

    def series(topic: str) -> list[tuple[float, Any]]:
        rows = [(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, m)
                for _, _, m in read_messages(run / "bag", [topic])]  # fmt: skip
        return sorted(rows, key=lambda row: row[0])

    states, references = series(PLANT_STATE), series(ATTITUDE_REFERENCE)
    t_state = np.array([t for t, _ in states])
    expected = {
        "altitude": [(t_state, np.array([m.altitude_m for _, m in states]) / 1000.0)],
        "q1": [
            (t_state, np.array([m.orientation.x for _, m in states])),
            (
                np.array([t for t, _ in references]),
                np.array([m.orientation.x for _, m in references]),
            ),
        ],
        "wx": [(t_state, np.array([m.angular_velocity.x for _, m in states]))],
    }
    for stem, lines in expected.items():
        assert len(drawn[stem]) >= len(lines), stem
        for (x, y), (x_drawn, y_drawn) in zip(lines, drawn[stem][: len(lines)], strict=True):
            np.testing.assert_allclose(np.asarray(x_drawn), x, rtol=0, atol=1e-9, err_msg=stem)
            np.testing.assert_array_equal(np.asarray(y_drawn), y, err_msg=stem)
