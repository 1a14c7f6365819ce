"""The third-party node API of acrv_gnc.nodes.lockstep (issue "Bring your own flight-software
node", item 5): the names and signatures docs/node_contract.md, section 6, documents. A change
here breaks every node built on it, so it is a deliberate edit of this table and of the doc."""

from __future__ import annotations

import inspect
from pathlib import Path

from acrv_gnc.nodes import lockstep
from acrv_gnc.nodes.lockstep import LockstepNode

DOC = Path(__file__).resolve().parents[2] / "docs" / "node_contract.md"

#: callable -> its signature as inspect prints it (string annotations: the module defers them)
SIGNATURES = {
    "LockstepNode.__init__": "(self, name: 'str') -> 'None'",
    "LockstepNode.add_input": (
        "(self, topic: 'str', msg_type: 'type', "
        "needed_step: 'Callable[[int], int] | None' = None) -> 'None'"
    ),
    "LockstepNode.add_output": "(self, msg_type: 'type', topic: 'str') -> 'Any'",
    "LockstepNode.compute": "(self, step: 'int', inputs: 'dict[str, Any]') -> 'None'",
    "LockstepNode.publish": (
        "(self, publisher: 'Any', step: 'int', values: 'dict[str, Any]', "
        "stamp_time_s: 'float | None' = None) -> 'None'"
    ),
    "LockstepNode.section_config": "(self, section: 'str', cls: 'type[ConfigT]') -> 'ConfigT'",
    "run_node": (
        "(node_factory: 'Callable[[], Node]', argv: 'Sequence[str] | None' = None) -> 'int'"
    ),
}


def _resolve(name: str) -> object:
    owner, _, attribute = name.rpartition(".")
    return getattr(LockstepNode, attribute) if owner else getattr(lockstep, attribute)


def test_the_public_names_are_the_documented_api() -> None:
    assert sorted(lockstep.__all__) == [
        "EXIT_CONFIG", "EXIT_TIMEOUT", "LockstepNode", "STEP_QOS", "run_node",
    ]  # fmt: skip
    assert (lockstep.EXIT_TIMEOUT, lockstep.EXIT_CONFIG) == (3, 4)  # docs/node_contract.md
    assert {"SECTIONS", "PARAMETERS"} <= set(vars(LockstepNode))
    assert inspect.isabstract(LockstepNode) and "compute" in LockstepNode.__abstractmethods__


def test_the_signatures_are_the_documented_ones() -> None:
    got = {name: str(inspect.signature(_resolve(name))) for name in SIGNATURES}  # type: ignore[arg-type]
    assert got == SIGNATURES


def test_the_contract_page_names_each_part_of_the_api() -> None:
    section = DOC.read_text().split("## 6.", 1)[1].split("\n## ", 1)[0]
    for name in ("LockstepNode", "add_input", "add_output", "compute", "publish", "run_node"):
        assert f"`{name}" in section, name
