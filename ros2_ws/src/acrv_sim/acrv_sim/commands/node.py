"""`./acrv node NAME`: one node of a run by itself, the way a target board runs it.

Processor-in-the-loop: `./acrv run --network --only plant,recorder` flies the plant and records
on one machine and waits for the other nodes to join on its domain; on the target computer each
of them starts with

    ./acrv node navigation --params params.yaml --domain 42 --network --interface 10.0.0.2 \\
        --peers 10.0.0.1

(the runner prints the exact commands). `--params FILE` is the run's params.yaml (copied from
the run directory) or `--run-dir DIR` a copy of the run directory; the node reads only its own
section. The process becomes the node (exec): its log goes to the terminal, a Ctrl-C reaches it
as it would reach `ros2 run`, its exit status is the node's (0 done, 3 an input timed out, 5 a
foreign writer on its topics). On this machine the domain's lock (`acrv_sim.engines.domain_lock`)
decides: a run that waits for NAME (`--only`) is joined; a free domain is held by the node for
as long as it lives; a run that does not wait for NAME is refused (exit 2).
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path
from typing import Any

from acrv_gnc.graph import NODES
from acrv_sim.engines.dds import add_network_arguments, validate_network_args
from acrv_sim.errors import UsageError, print_error

#: the nodes `./acrv node` starts: the flight software (the plant and the recorder run where the
#: run directory is, under `./acrv run --only plant,recorder`)
NODE_NAMES = tuple(name for name in NODES if name != "plant")


def node_command(args: Any) -> int:
    from acrv_sim.engines.dds import dds_environment
    from acrv_sim.engines.domain_lock import DomainBusyError, hold_for_node
    from acrv_sim.engines.runner import RunError, executable_path

    try:
        if args.name not in NODE_NAMES:
            raise UsageError(f"NAME: {args.name}: expected one of {', '.join(NODE_NAMES)}")
        params = _params_file(args)
        settings = validate_network_args(args)
        domain = _domain(args.domain)
        path = executable_path(*NODES[args.name])
        hold_for_node(domain, args.name)  # a lock it holds is inherited through the exec
    except (UsageError, RunError, DomainBusyError) as error:
        print_error(str(error))
        return 2
    state_dir = Path(args.run_dir) if args.run_dir else _own_dir()
    env = dds_environment(domain, args.network, state_dir, settings=settings)
    env.setdefault("ROS_LOG_DIR", str(state_dir / "logs" / "ros"))
    env["PYTHONUNBUFFERED"] = "1"
    where = settings.describe() if args.network else "loopback only"
    print(
        f"acrv node: /acrv/{args.name} on ROS_DOMAIN_ID={domain} ({where}), parameters {params}",
        file=sys.stderr,
        flush=True,
    )
    cmd = [sys.executable, str(path), "--ros-args", "--params-file", str(params)]
    os.execve(sys.executable, cmd, env)
    return 0  # not reached


def _params_file(args: Any) -> Path:
    if (args.params is None) == (args.run_dir is None):
        raise UsageError("--params/--run-dir: give one (the run's params.yaml, or its directory)")
    path = Path(args.params) if args.params is not None else Path(args.run_dir) / "params.yaml"
    what = "--params" if args.params is not None else "--run-dir"
    if not path.is_file():
        raise UsageError(f"{what}: {path}: not found; expected a run's params.yaml")
    check_params_file(path, args.name, what)
    return path.resolve()


#: What rcl's parameter-file parser takes as a value (a list holds one of these types)
ROS_PARAMETER_TYPES = (bool, int, float, str)
INT64 = 1 << 63


def check_params_file(path: Path, name: str, what: str = "--params") -> None:
    """Refuse (UsageError, one line) a parameter file rcl would reject with a traceback: not
    UTF-8 YAML, YAML tags or aliases, no section for /acrv/NAME, values rcl cannot type."""
    from acrv_sim.config.scenario import ScenarioError, read_yaml_file, show

    try:
        document = read_yaml_file(path, what)
    except ScenarioError as error:
        raise UsageError(str(error)) from None
    node = f"/acrv/{name}"
    section = document.get(node)
    if not isinstance(section, dict) or not isinstance(section.get("ros__parameters"), dict):
        msg = f"{what}: {path}: no '{node}: ros__parameters:' mapping; expected a run's params.yaml"
        raise UsageError(msg)
    allowed = "expected a boolean, integer, number or string, or a non-empty list of one of them"
    for key, value in _leaves(section["ros__parameters"], f"{node}.ros__parameters"):
        items = value if isinstance(value, list) else [value]
        kinds = {bool if isinstance(v, bool) else type(v) for v in items}
        fine = bool(items) and len(kinds) == 1 and kinds <= set(ROS_PARAMETER_TYPES)
        fine = fine and all(-INT64 <= v < INT64 for v in items if type(v) is int)
        if not fine:
            raise UsageError(f"{what}: {path}: {key}: {show(value)}: {allowed}")


def _leaves(mapping: dict[Any, Any], prefix: str) -> list[tuple[str, Any]]:
    found: list[tuple[str, Any]] = []
    for key, value in mapping.items():
        dotted = f"{prefix}.{key}"
        if isinstance(value, dict) and value:
            found.extend(_leaves(value, dotted))
        else:
            found.append((dotted, value))
    return found


def _domain(text: Any) -> int:
    from acrv_sim.engines.domain_lock import parse_domain

    try:
        return parse_domain(text)
    except ValueError as error:
        raise UsageError(f"--domain: {text}: {error} (the run's ROS_DOMAIN_ID)") from None


def _own_dir() -> Path:
    """A per-user directory for the node's DDS profile and ROS logs (no run directory given)."""
    path = Path(tempfile.gettempdir()) / f"acrv-node-{os.getuid()}"
    path.mkdir(mode=0o700, exist_ok=True)
    return path


def register(subparsers: Any, handlers: dict[str, Any]) -> None:
    parser = subparsers.add_parser(
        "node",
        help="start one node of a run by itself (processor-in-the-loop, on another computer)",
        description=__doc__.split("\n\n")[0] if __doc__ else None,
    )
    parser.add_argument("name", metavar="NAME", help=f"one of {', '.join(NODE_NAMES)}")
    parser.add_argument("--params", type=Path, help="the run's params.yaml")
    parser.add_argument("--run-dir", type=Path, help="a copy of the run directory")
    parser.add_argument("--domain", required=True, metavar="ID", help="the run's ROS_DOMAIN_ID")
    add_network_arguments(parser)
    handlers["node"] = node_command
