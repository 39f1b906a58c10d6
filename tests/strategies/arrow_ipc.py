"""Arrow IPC streams written by hand: frames that bypass ``encode_frame``'s own checks.

:func:`write_stream` writes any columns and schema metadata the way ``schemas.frames`` lays
a frame out; :class:`BatchLayout` finds the lengths, null counts and buffer sizes in a stream's
record batch metadata so a test can make them lie about the body.
"""

from __future__ import annotations

import struct
from collections.abc import Mapping
from dataclasses import dataclass

import pyarrow as pa

from schemas.frames import _fb_field, _fb_table

Metadata = Mapping[str | bytes, str | bytes]
_MESSAGE_BODY_LENGTH, _MESSAGE_HEADER = 3, 2  # flatbuffer field ids (format/Message.fbs)
_BATCH_LENGTH, _BATCH_NODES, _BATCH_BUFFERS = 0, 1, 2
_CONTINUATION = 0xFFFFFFFF


def samples_type(value_type: pa.DataType, n_samples: int) -> pa.DataType:
    """``fixed_size_list<item: value_type not null>[n_samples]``, as ``encode_frame`` writes."""
    return pa.list_(pa.field("item", value_type, nullable=False), n_samples)


def write_stream(
    columns: Mapping[str, pa.Array],
    metadata: Metadata | None,
    *,
    batches: int = 1,
    compression: str | None = None,
) -> bytes:
    """An Arrow IPC stream of ``batches`` copies of one record batch of ``columns``.

    Fields are non-nullable unless their array holds nulls (``encode_frame`` marks every
    field non-nullable). Nothing is checked beyond what pyarrow itself needs to write.
    """
    schema = pa.schema(
        [pa.field(name, a.type, nullable=a.null_count > 0) for name, a in columns.items()],
        metadata=dict(metadata) if metadata is not None else None,
    )
    batch = pa.RecordBatch.from_arrays(list(columns.values()), schema=schema)
    sink = pa.BufferOutputStream()
    options = pa.ipc.IpcWriteOptions(compression=compression)
    with pa.ipc.new_stream(sink, schema, options=options) as writer:
        for _ in range(batches):
            writer.write_batch(batch)
    return sink.getvalue().to_pybytes()


@dataclass(frozen=True)
class BatchLayout:
    """Where the first record batch of a stream keeps its sizes (positions in the payload).

    Attributes
    ----------
    payload : bytes
        The stream.
    schema_end : int
        End of the schema message (where the record batch message starts).
    body_at : int
        Start of the record batch's body (buffer offsets count from it).
    length_at : int
        The batch's row count (int64).
    node_at : tuple of int
        One ``FieldNode`` (int64 length, int64 null count) per array, depth first: the
        columns in order, the child of ``samples`` after it.
    buffer_at : tuple of int
        One ``Buffer`` (int64 offset into the body, int64 length) per buffer, depth first
        (validity then data of each array).
    """

    payload: bytes
    schema_end: int
    body_at: int
    length_at: int
    node_at: tuple[int, ...]
    buffer_at: tuple[int, ...]

    @classmethod
    def of(cls, payload: bytes) -> BatchLayout:
        buf = memoryview(payload)
        pos, schema_end = 0, None
        while True:
            marker, size = struct.unpack_from("<Ii", buf, pos)
            if marker != _CONTINUATION or size <= 0:
                raise ValueError("the stream holds no record batch")
            meta = pos + 8
            message = _fb_table(buf, meta)
            body_at = _fb_field(buf, message, _MESSAGE_BODY_LENGTH)
            body = struct.unpack_from("<q", buf, body_at)[0] if body_at else 0
            if schema_end is None:
                schema_end = meta + size + body
                pos = schema_end
                continue
            batch = _fb_table(buf, _fb_field(buf, message, _MESSAGE_HEADER))
            nodes = _fb_table(buf, _fb_field(buf, batch, _BATCH_NODES))
            buffers = _fb_table(buf, _fb_field(buf, batch, _BATCH_BUFFERS))
            return cls(
                payload,
                schema_end,
                meta + size,
                _fb_field(buf, batch, _BATCH_LENGTH),
                _vector_items(buf, nodes),
                _vector_items(buf, buffers),
            )

    def length(self) -> int:
        return self._get(self.length_at)

    def node(self, i: int) -> tuple[int, int]:
        """(length, null count) of array ``i``."""
        return self._get(self.node_at[i]), self._get(self.node_at[i] + 8)

    def buffer(self, i: int) -> tuple[int, int]:
        """(offset, length) of buffer ``i``."""
        return self._get(self.buffer_at[i]), self._get(self.buffer_at[i] + 8)

    def patched(self, changes: Mapping[int, int]) -> bytes:
        """The payload with the int64 at each position of ``changes`` replaced."""
        out = bytearray(self.payload)
        for at, value in changes.items():
            struct.pack_into("<q", out, at, value)
        return bytes(out)

    def _get(self, at: int) -> int:
        return struct.unpack_from("<q", self.payload, at)[0]


def _vector_items(buf: memoryview, vector: int) -> tuple[int, ...]:
    """Positions of the 16-byte structs of a flatbuffer vector."""
    count = struct.unpack_from("<I", buf, vector)[0]
    return tuple(vector + 4 + 16 * i for i in range(count))
