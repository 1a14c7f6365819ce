"""A fast CDR codec for the acrv_msgs types: message values <-> serialized bytes, no message objects.

rclpy builds a message object field by field through validating Python setters (about 0.1–0.4 ms
for a VehicleState here) and then serializes it; on the step chain's critical path that costs more
than the flight software itself. This codec packs the same bytes in one `struct.pack` (the
publisher takes them as a serialized message) and unpacks received bytes (a `raw=True`
subscription) straight into the value dicts the cores use. Layout: ROS 2's CDR (XCDR1, little
endian, 4-byte encapsulation header 00 01 00 00); each primitive aligned to its size (at most 8)
from the start of the payload; strings and sequences as a uint32 count then the elements (strings
NUL-terminated). Bytes are identical to `rclpy.serialization.serialize_message` (tested).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from rosidl_parser import definition as idl

from acrv_gnc.schedule import stamp_seconds

_PRIMITIVES: dict[str, tuple[str, int, Any]] = {
    "double": ("d", 8, np.float64),
    "float": ("f", 4, np.float32),
    "int8": ("b", 1, np.int8),
    "uint8": ("B", 1, np.uint8),
    "int16": ("h", 2, np.int16),
    "uint16": ("H", 2, np.uint16),
    "int32": ("i", 4, np.int32),
    "uint32": ("I", 4, np.uint32),
    "int64": ("q", 8, np.int64),
    "uint64": ("Q", 8, np.uint64),
    "boolean": ("?", 1, np.bool_),
    "octet": ("B", 1, np.uint8),
}
_ENCAPSULATION = b"\x00\x01\x00\x00"
# how `decode` places one value: as the unpacked item, as a numpy array of items, as a string
_SCALAR, _ARRAY, _STRING = "scalar", "array", "string"
_COUNT = struct.Struct("<I")
_GROUPS = {
    "geometry_msgs/Point": ("x", "y", "z"),
    "geometry_msgs/Vector3": ("x", "y", "z"),
    "geometry_msgs/Quaternion": ("x", "y", "z", "w"),
}


@dataclass(frozen=True)
class _Leaf:
    """One primitive, fixed array, string or sequence at a (dotted) path of the message."""

    path: tuple[str, ...]
    kind: str  # "scalar" | "array" | "string" | "sequence"
    code: str
    size: int
    count: int
    dtype: Any


def _leaves(message_class: Any, prefix: tuple[str, ...] = ()) -> list[_Leaf]:
    out: list[_Leaf] = []
    fields = message_class.get_fields_and_field_types()
    for name, slot in zip(fields, message_class.SLOT_TYPES, strict=True):
        path = (*prefix, name)
        if isinstance(slot, idl.BasicType):
            code, size, dtype = _PRIMITIVES[slot.typename]
            out.append(_Leaf(path, "scalar", code, size, 1, dtype))
        elif isinstance(slot, idl.AbstractString):
            out.append(_Leaf(path, "string", "s", 1, 0, None))
        elif isinstance(slot, idl.NamespacedType):
            import importlib

            module = importlib.import_module(".".join(slot.namespaces))
            out.extend(_leaves(getattr(module, slot.name), path))
        elif isinstance(slot, idl.Array) and isinstance(slot.value_type, idl.BasicType):
            code, size, dtype = _PRIMITIVES[slot.value_type.typename]
            out.append(_Leaf(path, "array", code, size, slot.size, dtype))
        elif isinstance(slot, idl.AbstractSequence) and isinstance(slot.value_type, idl.BasicType):
            code, size, dtype = _PRIMITIVES[slot.value_type.typename]
            out.append(_Leaf(path, "sequence", code, size, 0, dtype))
        else:
            msg = f"{message_class.__name__}.{name}: field type {slot!r} is not supported by the codec"
            raise TypeError(msg)
    return out


def _pad(offset: int, size: int) -> int:
    return (-offset) % min(size, 8)


class MessageCodec:
    """Encode/decode one message type (see the module docstring)."""

    def __init__(self, message_class: type) -> None:
        self.message_class = message_class
        self.leaves = _leaves(message_class)
        # top-level field -> how its value appears in the value dict
        self._groups: dict[str, tuple[str, ...]] = {}
        fields = message_class.get_fields_and_field_types()  # type: ignore[attr-defined]
        for name, type_name in fields.items():
            if type_name in _GROUPS:
                self._groups[name] = _GROUPS[type_name]
        self._formats: dict[tuple[int, ...], struct.Struct] = {}
        self._readers: dict[tuple[int, ...], Any] = {}
        # what `_scan_lengths` walks: the leaves up to the last string/sequence (the lengths are
        # all read there), each as (variable, string, alignment, bytes: of the leaf when fixed,
        # of one element when a sequence)
        variable = [i for i, leaf in enumerate(self.leaves) if leaf.kind in ("string", "sequence")]
        self._scan_plan = tuple(
            (
                leaf.kind in ("string", "sequence"),
                leaf.kind == "string",
                min(leaf.size, 8),
                leaf.size if leaf.kind == "sequence" else leaf.count * leaf.size,
            )
            for leaf in self.leaves[: variable[-1] + 1 if variable else 0]
        )

    def _layout(self, lengths: tuple[int, ...]) -> struct.Struct:
        """The whole message as one struct, for the given string/sequence lengths (cached)."""
        cached = self._formats.get(lengths)
        if cached is not None:
            return cached
        fmt = ["<"]
        offset = 0
        variable = iter(lengths)
        for leaf in self.leaves:
            if leaf.kind in ("string", "sequence"):
                count = next(variable)
                pad = _pad(offset, 4)
                fmt.append(f"{pad}xI" if pad else "I")
                offset += pad + 4
                if leaf.kind == "string":
                    fmt.append(f"{count}s")  # count includes the terminating NUL
                    offset += count
                else:
                    pad = _pad(offset, leaf.size) if count else 0
                    fmt.append(f"{pad}x" if pad else "")
                    fmt.append(f"{count}{leaf.code}")
                    offset += pad + count * leaf.size
            else:
                pad = _pad(offset, leaf.size)
                if pad:
                    fmt.append(f"{pad}x")
                fmt.append(f"{leaf.count}{leaf.code}" if leaf.kind == "array" else leaf.code)
                offset += pad + leaf.count * leaf.size
        layout = struct.Struct("".join(fmt))
        self._formats[lengths] = layout
        return layout

    # -- encode -------------------------------------------------------------------------------

    def _plan(self) -> list[tuple[str, str, _Leaf | None]]:
        """Top-level fields in order: (name, how to encode it, its leaf)."""
        plan: list[tuple[str, str, _Leaf | None]] = []
        seen: set[str] = set()
        for leaf in self.leaves:
            head = leaf.path[0]
            if head in seen:
                continue
            seen.add(head)
            if head == "header":
                plan.append((head, "header", None))
            elif head == "step":
                plan.append((head, "step", leaf))
            elif head in self._groups:
                plan.append((head, "group", None))
            else:
                plan.append((head, leaf.kind, leaf))
        return plan

    def encode(
        self, values: dict[str, Any], *, step: int, sec: int, nanosec: int, frame_id: str = "eci"
    ) -> bytes:
        """Serialized message: `values` named like the fields (vectors as arrays), header, step."""
        plan = self.__dict__.get("_encode_plan")
        if plan is None:
            plan = self.__dict__["_encode_plan"] = self._plan()
        flat: list[Any] = []
        lengths: list[int] = []
        for name, how, leaf in plan:
            if how == "header":
                data = frame_id.encode() + b"\x00"
                lengths.append(len(data))
                flat.extend((sec, nanosec, len(data), data))
                continue
            if how == "step":
                flat.append(int(step))
                continue
            value = values.get(name)
            if how == "group":
                size = len(self._groups[name])
                if value is None:
                    flat.extend([0.0] * size)
                else:
                    items = np.asarray(value, dtype=np.float64).reshape(-1).tolist()
                    if len(items) != size:
                        msg = f"field {name}: expected {size} elements, got {len(items)}"
                        raise ValueError(msg)
                    flat.extend(items)
            else:
                assert leaf is not None
                if how == "scalar":
                    flat.append(_scalar(value, leaf))
                elif how == "array":
                    flat.extend(_elements(value, leaf, leaf.count))
                else:
                    items = _elements(value, leaf, None)
                    lengths.append(len(items))
                    flat.append(len(items))
                    flat.extend(items)
        return _ENCAPSULATION + self._layout(tuple(lengths)).pack(*flat)

    # -- decode -------------------------------------------------------------------------------

    def decode(self, raw: bytes) -> dict[str, Any]:
        """Values of a serialized message: vectors/quaternions as arrays, scalars as Python numbers,
        fixed arrays and sequences as numpy arrays, the header stamp as `time_s` (s)."""
        payload = memoryview(raw)[4:]
        lengths = self._scan_lengths(payload)
        reader = self._readers.get(lengths)
        if reader is None:
            reader = self._readers[lengths] = self._reader(lengths)
        layout, fields, (sec, nanosec) = reader
        items = layout.unpack_from(payload)
        out: dict[str, Any] = {}
        for name, how, start, stop, dtype in fields:
            if how is _SCALAR:
                out[name] = items[start]
            elif how is _ARRAY:
                out[name] = np.array(items[start:stop], dtype=dtype)
            else:
                out[name] = items[start][:-1].decode()
        out["time_s"] = stamp_seconds(items[sec], items[nanosec])
        return out

    def _reader(
        self, lengths: tuple[int, ...]
    ) -> tuple[struct.Struct, list[tuple[str, str, int, int, Any]], tuple[int, int]]:
        """How `decode` reads a message with these string/sequence lengths: its struct, one
        (field, how, first item, end item, dtype) per value of the dict (in the order `_assemble`
        gives them), and the items of the header stamp's sec and nanosec."""
        fields: list[tuple[str, str, int, int, Any]] = []
        stamp = {"sec": 0, "nanosec": 0}
        variable = iter(lengths)
        index = 0
        for leaf in self.leaves:
            head = leaf.path[0]
            if leaf.kind == "scalar":
                width, start, how, dtype = 1, index, _SCALAR, None
            elif leaf.kind == "array":
                width, start, how, dtype = leaf.count, index, _ARRAY, leaf.dtype
            elif leaf.kind == "string":
                next(variable)
                width, start, how, dtype = 2, index + 1, _STRING, None
            else:
                count = next(variable)
                width, start, how, dtype = 1 + count, index + 1, _ARRAY, leaf.dtype
            if head == "header":
                if leaf.path[-1] in stamp:
                    stamp[leaf.path[-1]] = index
            elif head in self._groups:
                if fields and fields[-1][0] == head:  # the group's members are consecutive items
                    fields[-1] = (head, _ARRAY, fields[-1][2], index + 1, np.float64)
                else:
                    fields.append((head, _ARRAY, index, index + 1, np.float64))
            else:
                fields.append((head, how, start, index + width, dtype))
            index += width
        return self._layout(lengths), fields, (stamp["sec"], stamp["nanosec"])

    def _assemble(self, values: list[Any]) -> tuple[dict[str, Any], tuple[Any, Any]]:
        """The value dict of `decode` from one value per leaf (group members as lists, not yet
        arrays) and the header stamp's (sec, nanosec)."""
        out: dict[str, Any] = {}
        stamp = {"sec": 0, "nanosec": 0}
        for leaf, value in zip(self.leaves, values, strict=True):
            head = leaf.path[0]
            if head == "header":
                if leaf.path[-1] in stamp:
                    stamp[leaf.path[-1]] = value
            elif head in self._groups:
                out.setdefault(head, []).append(value)
            else:
                out[head] = value
        return out, (stamp["sec"], stamp["nanosec"])

    def decode_columns(self, raws: Sequence[bytes]) -> dict[str, np.ndarray]:
        """The values of many serialized messages as columns, in the order given: exactly what
        stacking `decode` of each would give (same keys, dtypes and values), in numpy's time.

        Messages of one byte size whose string/sequence counts agree share one layout (each count
        fixes the offset of the next, so agreeing counts mean identical offsets) and are read as
        one structured array; any other message is decoded on its own (a malformed one raises
        as `decode` does)."""
        if not raws:
            return {}
        by_size: dict[int, list[int]] = {}
        for index, raw in enumerate(raws):
            by_size.setdefault(len(raw), []).append(index)
        parts: list[tuple[np.ndarray, dict[str, np.ndarray]]] = []
        for size, indices in by_size.items():
            block = np.frombuffer(b"".join(raws[i] for i in indices), dtype=np.uint8)
            block = block.reshape(len(indices), size)[:, 4:]
            lengths = self._scan_lengths(memoryview(raws[indices[0]])[4:])
            layout = self._structured(lengths, size - 4)
            if layout is not None:
                dtype, count_fields = layout
                records = np.ascontiguousarray(block).view(dtype).reshape(-1)
                agree = [records[name] == records[name][0] for name in count_fields]
                same = np.logical_and.reduce(agree) if agree else np.ones(len(indices), bool)
                if same.all():
                    parts.append((np.asarray(indices), self._columns_of(records)))
                    continue
            rows = [self.decode(raws[i]) for i in indices]
            parts.append(
                (np.asarray(indices), {key: np.asarray([r[key] for r in rows]) for key in rows[0]})
            )
        order = np.argsort(np.concatenate([indices for indices, _ in parts]), kind="stable")
        keys = list(parts[0][1])
        return {key: np.concatenate([columns[key] for _, columns in parts])[order] for key in keys}

    def _structured(
        self, lengths: tuple[int, ...], payload_size: int
    ) -> tuple[np.dtype, list[str]] | None:
        """The numpy record of a `payload_size`-byte message for these string/sequence lengths
        (the layout of `_layout`; trailing bytes, such as CDR's final alignment, ignored as
        `decode` ignores them) and the names of its count fields; None if the layout does not
        fit in the payload or a sequence is empty."""
        names: list[str] = []
        formats: list[Any] = []
        offsets: list[int] = []
        counts: list[str] = []
        offset = 0
        variable = iter(lengths)
        for number, leaf in enumerate(self.leaves):
            name = f"f{number}"
            if leaf.kind in ("string", "sequence"):
                count = next(variable)
                offset += _pad(offset, 4)
                names.append(f"{name}_count")
                formats.append("<u4")
                offsets.append(offset)
                counts.append(f"{name}_count")
                offset += 4
                if leaf.kind == "string":
                    names.append(name)
                    formats.append(f"S{count}")
                    offsets.append(offset)
                    offset += count
                    continue
                if count == 0:
                    return None
                offset += _pad(offset, leaf.size)
                names.append(name)
                formats.append((np.dtype(leaf.dtype).newbyteorder("<"), (count,)))
                offsets.append(offset)
                offset += count * leaf.size
                continue
            offset += _pad(offset, leaf.size)
            names.append(name)
            element = np.dtype(leaf.dtype).newbyteorder("<")
            formats.append((element, (leaf.count,)) if leaf.kind == "array" else element)
            offsets.append(offset)
            offset += leaf.count * leaf.size
        if offset > payload_size:
            return None
        layout: Any = {
            "names": names,
            "formats": formats,
            "offsets": offsets,
            "itemsize": payload_size,
        }
        return np.dtype(layout), counts

    def _columns_of(self, records: np.ndarray) -> dict[str, np.ndarray]:
        """`decode`'s values, stacked, from records of `_structured`."""
        values: list[Any] = []
        for number, leaf in enumerate(self.leaves):
            field = records[f"f{number}"]
            if leaf.kind == "scalar":
                # decode gives Python numbers: floats become float64, integers int64
                value: Any = field.astype(
                    np.float64 if leaf.code in "fd" else bool if leaf.code == "?" else np.int64
                )
            elif leaf.kind == "string":
                value = np.asarray([item[:-1].decode() for item in field.tolist()])
            else:
                value = field.astype(leaf.dtype)
            values.append(value)
        out, (sec, nanosec) = self._assemble(values)
        for name in self._groups:
            out[name] = np.stack(out[name], axis=-1).astype(np.float64)
        out["time_s"] = sec.astype(np.float64) + nanosec.astype(np.float64) * 1e-9
        return out

    def _scan_lengths(self, payload: memoryview) -> tuple[int, ...]:
        """The string/sequence lengths, read by walking the layout up to the last of them."""
        lengths: list[int] = []
        offset = 0
        for variable, string, alignment, size in self._scan_plan:
            if variable:
                offset += (-offset) % 4
                (count,) = _COUNT.unpack_from(payload, offset)
                lengths.append(count)
                offset += 4
                if string:
                    offset += count
                elif count:
                    offset += (-offset) % alignment + count * size
            else:
                offset += (-offset) % alignment + size
        return tuple(lengths)


def _scalar(value: Any, leaf: _Leaf) -> Any:
    if value is None:
        return False if leaf.code == "?" else 0
    if leaf.code in "fd":
        return float(value)
    array = np.asarray(value)
    if leaf.code == "?":
        return bool(array.reshape(()))
    return int(array.reshape(()))


def _elements(value: Any, leaf: _Leaf, count: int | None) -> list[Any]:
    if value is None:
        return [0] * (count or 0) if leaf.code != "?" else [False] * (count or 0)
    array = np.asarray(value).reshape(-1)
    if count is not None and array.size != count:
        msg = f"field {'.'.join(leaf.path)}: expected {count} elements, got {array.size}"
        raise ValueError(msg)
    if leaf.code in "fd":
        return [float(v) for v in array.astype(np.float64)]
    if leaf.code == "?":
        return [bool(v) for v in array]
    return [int(v) for v in array]


_CODECS: dict[type, MessageCodec] = {}


def codec_for(message_class: type) -> MessageCodec:
    """The (cached) codec of a message type."""
    codec = _CODECS.get(message_class)
    if codec is None:
        codec = _CODECS[message_class] = MessageCodec(message_class)
    return codec
