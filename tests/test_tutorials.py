"""Every command of the tutorial (docs/tutorials.md) is executed, as the page prints it.

The rule is the page's own, stated at its top: each block fenced ```bash is run, in order, in
one fresh directory where ./acrv is a link to the repository's (so the tutorial's runs/ is that
directory's), with `bash -e`; blocks fenced ```text (the long commands) are not. After the
blocks, what the page says each command gives is checked against the files it wrote.
"""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import pytest
import yaml

REPO_ROOT = Path(__file__).resolve().parents[1]
TUTORIAL = REPO_ROOT / "docs" / "tutorials.md"
FENCE = re.compile(r"^```(\w*)\n(.*?)^```$", re.MULTILINE | re.DOTALL)

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def fenced_blocks(text: str) -> list[tuple[str, str]]:
    """(language, body) of every fenced block of a Markdown page, in order."""
    return [(match.group(1), match.group(2)) for match in FENCE.finditer(text)]


def executed_blocks(text: str) -> list[str]:
    """The blocks the tutorial test runs: those fenced ```bash, nothing else."""
    return [body for language, body in fenced_blocks(text) if language == "bash"]


def test_the_fence_rule_picks_bash_blocks_only() -> None:
    page = "a\n```bash\n./acrv run\n```\nb\n```text\n./acrv montecarlo\n```\n```python\nx\n```\n"
    assert fenced_blocks(page) == [
        ("bash", "./acrv run\n"),
        ("text", "./acrv montecarlo\n"),
        ("python", "x\n"),
    ]
    assert executed_blocks(page) == ["./acrv run\n"]


def test_the_tutorial_states_its_rule_and_keeps_the_long_commands_out() -> None:
    text = TUTORIAL.read_text()
    assert "Every `bash` block on this page is executed by the test suite" in text
    run = "\n".join(executed_blocks(text))
    assert "montecarlo" not in run, "a campaign is a long command: fence it ```text"
    assert len(executed_blocks(text)) >= 6, "the tutorial lost its executed blocks"
    for line in run.splitlines():
        if line.startswith("./acrv run"):
            assert "termination.max_time_s=" in line, f"a whole entry is long: {line}"


def test_every_tutorial_command_runs(tmp_path: Path) -> None:
    (tmp_path / "acrv").symlink_to(REPO_ROOT / "acrv")
    for number, block in enumerate(executed_blocks(TUTORIAL.read_text()), start=1):
        result = subprocess.run(
            ["bash", "-e", "-c", block],
            cwd=tmp_path,
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert result.returncode == 0, (
            f"tutorial block {number} failed (exit {result.returncode}):\n{block}\n"
            f"{result.stdout[-2000:]}\n{result.stderr[-3000:]}"
        )
        if "--fsw" in block:
            assert re.search(r"^identical: \d+ messages on 5 topics$", result.stdout, re.M), (
                result.stdout
            )
    runs = tmp_path / "runs"
    # step 1: the in-process flight ends at the time limit the page sets
    first = json.loads((runs / "first" / "summary.json").read_text())
    assert first["engine"] == "inprocess"
    assert first["end_condition"] == "time_limit"
    assert first["sim_time_s"] == pytest.approx(20.0)
    # step 2: the graph run, with its bag
    graph = json.loads((runs / "graph" / "summary.json").read_text())
    assert graph["engine"] == "ros"
    assert graph["end_condition"] == "time_limit"
    assert graph["sim_time_s"] == pytest.approx(5.0)
    assert (runs / "graph" / "bag" / "metadata.yaml").is_file()
    # step 3: the report
    assert (runs / "graph" / "report" / "report.md").is_file()
    # step 4: one table per topic; the plant state at 100 Hz over 5 s is steps 0..500
    rows = (runs / "graph_tables" / "acrv_plant_state.csv").read_text().splitlines()
    assert len(rows) == 1 + 5 * 100 + 1  # header + states
    # step 6: the parameter file and the scenario beside it, which it names
    params = yaml.safe_load((runs / "short_entry.yaml").read_text())
    scenario_file = params["/acrv/plant"]["ros__parameters"]["scenario_file"]
    assert Path(scenario_file).name == "short_entry.scenario.yaml"
    scenario = yaml.safe_load((runs / "short_entry.scenario.yaml").read_text())
    assert scenario["termination"]["max_time_s"] == 5
