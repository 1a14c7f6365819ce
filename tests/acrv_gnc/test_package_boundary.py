"""The flight software does not need the simulator: no module of acrv_gnc imports acrv_sim
(imports run sim -> gnc only). Read from the source, so a lazy import inside a function counts."""

from __future__ import annotations

import ast
from pathlib import Path

GNC = Path(__file__).resolve().parents[2] / "ros2_ws" / "src" / "acrv_gnc" / "acrv_gnc"


def imported_modules(path: Path) -> set[str]:
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


def test_no_flight_software_module_imports_the_simulator() -> None:
    offenders = {
        str(path.relative_to(GNC)): sorted(
            m for m in imported_modules(path) if m.split(".")[0] == "acrv_sim"
        )
        for path in GNC.rglob("*.py")
    }
    offenders = {k: v for k, v in offenders.items() if v}
    assert not offenders, offenders
