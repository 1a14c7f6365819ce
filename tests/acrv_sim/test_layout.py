"""The import directions acrv_sim's package docstring draws, checked on every module's imports
(module level and inside functions): a module imports only layers below its own, or modules of
its own folder; the commands sit on top, under the two entry points; acrv_gnc never imports
acrv_sim (test_package_boundary). Every ./acrv command is in acrv_sim/commands/: no module
elsewhere builds an argparse command."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "ros2_ws" / "src" / "acrv_sim" / "acrv_sim"

#: layer (a folder, or a module at the top) -> rank: a layer imports only layers of lower rank
RANK = {
    "errors": 0,
    "terminal": 0,
    "files": 1,
    "config": 1,
    "analysis": 2,
    "models": 2,
    "campaigns": 3,
    "recording": 4,
    "engines": 5,
    "nodes": 6,
    "commands": 7,
    "api": 8,
    "cli": 8,
}
#: what makes a module a command: it adds a parser to ./acrv's subcommands
COMMAND_CALLS = {"add_parser", "add_subparsers"}


def modules() -> dict[str, Path]:
    found = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE).with_suffix("").parts
        if "data" in parts:
            continue  # table generators, run by hand
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        found[name or "__init__"] = path
    return found


def part_of(module: str) -> str:
    return module.split(".")[0]


def imported(path: Path, known: set[str]) -> set[str]:
    """The acrv_sim modules `path` imports, anywhere in it."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        names: list[str] = []
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("acrv_sim"):
            base = node.module.removeprefix("acrv_sim").lstrip(".")
            names = [f"{base}.{a.name}".lstrip(".") for a in node.names] + [base]
        elif isinstance(node, ast.Import):
            names = [a.name.removeprefix("acrv_sim.") for a in node.names]
            names = [n for n in names if n in known]
        for name in names:
            while name and name not in known:
                name = name.rpartition(".")[0]
            if name:
                out.add(name)
    return out


def test_every_module_has_a_part() -> None:
    assert set(map(part_of, modules())) - {"__init__"} <= set(RANK)


@pytest.mark.parametrize("module", sorted(modules()))
def test_imports_run_down_the_parts(module: str) -> None:
    known = set(modules())
    mine = part_of(module)
    if module == "__init__":
        return
    wrong = []
    for other in sorted(imported(modules()[module], known) - {module, "__init__"}):
        theirs = part_of(other)
        if theirs != mine and RANK[theirs] >= RANK[mine]:
            wrong.append(other)
    assert not wrong, f"{module} ({mine}) imports {wrong}, which are not below it"


def builds_a_command(path: Path) -> bool:
    """True if the module defines a `register` function or calls argparse's add_parser /
    add_subparsers (a ./acrv subcommand)."""
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.FunctionDef) and node.name == "register":
            return True
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
            if node.func.attr in COMMAND_CALLS:
                return True
    return False


@pytest.mark.parametrize("module", sorted(modules()))
def test_every_command_is_in_commands(module: str) -> None:
    if part_of(module) in ("commands", "cli"):
        return
    assert not builds_a_command(modules()[module]), f"{module} adds an ./acrv command"


def test_the_checks_can_fail(tmp_path: Path) -> None:
    """What the two checks are for: a recording module that imports the engines, or adds an
    ./acrv command, is caught."""
    path = tmp_path / "probe.py"
    path.write_text(
        "from acrv_sim.engines.runner import RosRun\n\n"
        "def register(subparsers, handlers):\n    subparsers.add_parser('probe')\n"
    )
    (other,) = imported(path, set(modules()))
    assert other == "engines.runner"
    assert RANK[part_of(other)] >= RANK["recording"]
    assert builds_a_command(path)
    assert not builds_a_command(modules()["recording.bag"])
