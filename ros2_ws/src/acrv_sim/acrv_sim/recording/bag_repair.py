"""`./acrv bag repair DIR`: make a bag whose writer was killed readable again.

A recorder killed with SIGKILL (or a power cut) leaves an MCAP file without its summary section
and footer, and no `metadata.yaml`; rosbags, `./acrv report` and `./acrv replay` refuse such a
bag although every chunk written before the kill is intact. The repair (the equivalent of
`ros2 bag reindex`) reads the file sequentially with mcap's stream reader, which needs no
footer, keeps every schema, channel and message up to the first incomplete record, writes them
into a fresh rosbag2 v9 MCAP bag (summary, footer, `metadata.yaml` with message counts, types
and offered QoS) next to the old one, and then atomically replaces the old files.
"""

from __future__ import annotations

import os
import shutil
import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

MCAP_MAGIC = b"\x89MCAP0\r\n"
ROS2_SCHEMA_ENCODING = "ros2msg"


class BagRepairError(RuntimeError):
    """Nothing readable in the bag (no MCAP file, not an MCAP file, ...)."""


@dataclass
class RepairResult:
    bag_dir: Path
    mcap_file: Path
    counts: dict[str, int] = field(default_factory=dict)
    #: why reading stopped before the end of the data section (None: the file was complete)
    truncated: str | None = None

    @property
    def messages(self) -> int:
        return sum(self.counts.values())


def find_mcap_bag_dir(path: Path) -> Path:
    """A bag directory (holding one .mcap file), given it or the run directory above it.

    A run directory's own ``bag/`` comes first: beside it lies ``viz.mcap``, which is no bag."""
    for candidate in (path / "bag", path):
        if candidate.is_dir() and list(candidate.glob("*.mcap")):
            return candidate
    msg = f"no MCAP bag at {path} (expected {path}/*.mcap or {path}/bag/*.mcap)"
    raise BagRepairError(msg)


def _mcap_file(bag_dir: Path) -> Path:
    files = sorted(bag_dir.glob("*.mcap"))
    if len(files) != 1:
        msg = f"{bag_dir}: expected one .mcap file, found {len(files)}"
        raise BagRepairError(msg)
    return files[0]


def is_complete(bag_dir: Path) -> bool:
    """True when the bag has its metadata.yaml and its MCAP file ends with the footer magic."""
    try:
        mcap_file = _mcap_file(bag_dir)
        with mcap_file.open("rb") as stream:
            stream.seek(-len(MCAP_MAGIC), os.SEEK_END)
            tail = stream.read()
    except (BagRepairError, OSError):
        return False
    return tail == MCAP_MAGIC and (bag_dir / "metadata.yaml").exists()


class _Scan:
    """Sequential read of an MCAP file up to its data end or its first incomplete record."""

    def __init__(self, mcap_file: Path) -> None:
        self.mcap_file = mcap_file
        self.truncated: str | None = None

    def records(self) -> Iterator[Any]:
        from mcap.exceptions import McapError
        from mcap.records import DataEnd, Footer
        from mcap.stream_reader import StreamReader

        with self.mcap_file.open("rb") as stream:
            reader = StreamReader(stream, validate_crcs=True)
            try:
                for record in reader.records:
                    if isinstance(record, (DataEnd, Footer)):
                        return
                    yield record
            except (McapError, EOFError, struct.error, ValueError, OSError) as error:
                self.truncated = f"{type(error).__name__}: {error}".rstrip(": ")
                return
        self.truncated = "the file ends without a data end record"


def _offered_qos(channel: Any) -> list[Any]:
    from rosbags.rosbag2.metadata import parse_qos

    text = channel.metadata.get("offered_qos_profiles", "")
    try:
        return parse_qos(text) if text else []
    except Exception:  # an unparsable profile is dropped, the messages are kept
        return []


def _typestore_for(schemas: dict[int, Any]) -> Any:
    from rosbags.typesys import get_types_from_msg

    from acrv_sim.recording.bag import make_typestore

    store = make_typestore()
    for schema in schemas.values():
        if schema.name in store.fielddefs or schema.encoding != "ros2msg":
            continue
        try:
            store.register(get_types_from_msg(schema.data.decode(), schema.name))
        except Exception:  # keep going: the hash of this type falls back below
            continue
    return store


def repair_bag(path: Path) -> RepairResult:
    """Rebuild the MCAP summary/footer and metadata.yaml of the bag at `path` (in place)."""
    from mcap.records import Channel, Schema

    bag_dir = find_mcap_bag_dir(path)
    mcap_file = _mcap_file(bag_dir)
    with mcap_file.open("rb") as stream:
        if stream.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            msg = f"{mcap_file} is not an MCAP file (bad magic)"
            raise BagRepairError(msg)

    # Pass 1: schemas and channels (they may come anywhere in the data section).
    schemas: dict[int, Any] = {}
    channels: dict[int, Any] = {}
    for record in _Scan(mcap_file).records():
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
    foreign = sorted({schema.encoding for schema in schemas.values()} - {ROS2_SCHEMA_ENCODING})
    if foreign:
        msg = (
            f"{mcap_file}: schemas of encoding {', '.join(map(repr, foreign))}: not a rosbag2 "
            f"bag (expected {ROS2_SCHEMA_ENCODING!r} message definitions)"
        )
        raise BagRepairError(msg)
    store = _typestore_for(schemas)
    work = bag_dir / ".repair"
    try:
        return _rewrite(bag_dir, mcap_file, work, schemas, channels, store)
    finally:  # a failed repair (a full disk) leaves the old bag as it was, and no work files
        shutil.rmtree(work, ignore_errors=True)


def _rewrite(
    bag_dir: Path,
    mcap_file: Path,
    work: Path,
    schemas: dict[int, Any],
    channels: dict[int, Any],
    store: Any,
) -> RepairResult:
    """Write the repaired bag under `work`, then swap it in (see `repair_bag`)."""
    from mcap.records import Message
    from rosbags.rosbag2 import StoragePlugin, Writer

    shutil.rmtree(work, ignore_errors=True)
    work.mkdir()
    new_dir = work / bag_dir.name
    writer = Writer(new_dir, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    connections: dict[int, Any] = {}
    for channel_id, channel in sorted(channels.items()):
        schema = schemas.get(channel.schema_id)
        if schema is None:
            continue
        try:
            rihs01 = store.hash_rihs01(schema.name)
        except Exception:
            rihs01 = "RIHS01_" + "0" * 64
        connections[channel_id] = writer.add_connection(
            channel.topic,
            schema.name,
            msgdef=schema.data.decode(),
            rihs01=rihs01,
            serialization_format=channel.message_encoding or "cdr",
            offered_qos_profiles=_offered_qos(channel),
        )
    result = RepairResult(bag_dir, mcap_file, counts={c.topic: 0 for c in channels.values()})

    # Pass 2: the messages, in file order.
    scan = _Scan(mcap_file)
    for record in scan.records():
        if isinstance(record, Message) and record.channel_id in connections:
            writer.write(connections[record.channel_id], record.log_time, record.data)
            result.counts[channels[record.channel_id].topic] += 1
    writer.close()
    result.truncated = scan.truncated

    # Swap in: the MCAP file first (one rename), then metadata.yaml (one rename).
    new_mcap = _mcap_file(new_dir)
    metadata_text = (new_dir / "metadata.yaml").read_text()
    if new_mcap.name != mcap_file.name:
        metadata_text = metadata_text.replace(new_mcap.name, mcap_file.name)
        (new_dir / "metadata.yaml").write_text(metadata_text)
    os.replace(new_mcap, mcap_file)
    os.replace(new_dir / "metadata.yaml", bag_dir / "metadata.yaml")
    return result


def describe(result: RepairResult) -> str:
    how = f"the file was cut off ({result.truncated})" if result.truncated else "the file was whole"
    return f"bag {result.bag_dir} repaired: {result.messages} messages kept; {how}"
