"""The A-scan frame: one Zenoh message, one Arrow IPC stream, one record batch of traces.

The format (version 1) is specified in ``docs/frames.md``; any language with an Arrow library
can produce it. This module is the only encoder and decoder of frames in ScanCloud.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
import pyarrow as pa

from schemas.ids import InvalidIdError, check_id

FRAME_KIND = "scancloud.ascan"
FRAME_VERSION = 1
MAX_FRAME_BYTES = 256 * 1024 * 1024
MAX_TRACES = 65_536
MIN_SAMPLES = 8
MAX_SAMPLES = 65_536
MAX_STACKS = 65_535

_HEADER_FLOATS = ("dt_ns", "time_zero_sample", "antenna_freq_hz", "antenna_offset_m")
_COLUMNS = {
    "seq": pa.int64(),
    "t_s": pa.float64(),
    "x_m": pa.float64(),
    "y_m": pa.float64(),
    "heading_rad": pa.float32(),
    "stacks": pa.uint16(),
}
_SAMPLE_TYPES = {pa.float32(): np.float32, pa.int16(): np.int16}


class RejectReason(StrEnum):
    """Why a frame was refused; the label of the ``frames_rejected_total`` counter."""

    MALFORMED = "malformed"
    NOT_A_FRAME = "not_a_frame"
    UNSUPPORTED_VERSION = "unsupported_version"
    BAD_SCHEMA = "bad_schema"
    BAD_SIZE = "bad_size"
    BAD_HEADER = "bad_header"
    NON_FINITE = "non_finite"
    BAD_SEQUENCE = "bad_sequence"
    KEY_MISMATCH = "key_mismatch"
    UNKNOWN_SURVEY = "unknown_survey"
    INCOMPATIBLE = "incompatible"


class FrameError(ValueError):
    """A frame that fails decoding or validation; it is rejected whole."""

    def __init__(self, reason: RejectReason, message: str) -> None:
        super().__init__(f"{reason.value}: {message}")
        self.reason = reason
        self.message = message


@dataclass(frozen=True)
class AscanFrame:
    """A decoded, validated batch of consecutive traces from one cart.

    Attributes
    ----------
    survey, cart : str
        Identifiers (see :func:`schemas.ids.check_id`).
    dt_ns : float
        Sample interval, ns (> 0).
    time_zero_sample : float
        Sample index of the transmit time, in ``[0, n_samples)``.
    antenna_freq_hz : float
        Antenna centre frequency, Hz (> 0).
    antenna_offset_m : float
        Tx-Rx separation, m (>= 0).
    seq : numpy.ndarray
        int64 (n,), strictly increasing sequence numbers, >= 0.
    t_s : numpy.ndarray
        float64 (n,), acquisition time, seconds since the Unix epoch.
    x_m, y_m : numpy.ndarray
        float64 (n,), antenna midpoint in the survey's frame, metres.
    heading_rad : numpy.ndarray
        float32 (n,), direction of travel, radians from +x.
    stacks : numpy.ndarray
        uint16 (n,), pulses averaged by the cart into each trace (>= 1).
    samples : numpy.ndarray
        float32 or int16 (n, n_samples), time last.
    """

    survey: str
    cart: str
    dt_ns: float
    time_zero_sample: float
    antenna_freq_hz: float
    antenna_offset_m: float
    seq: np.ndarray
    t_s: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    heading_rad: np.ndarray
    stacks: np.ndarray
    samples: np.ndarray

    @property
    def n_traces(self) -> int:
        return int(self.samples.shape[0])

    @property
    def n_samples(self) -> int:
        return int(self.samples.shape[1])

    @property
    def first_seq(self) -> int:
        return int(self.seq[0])


def encode_frame(frame: AscanFrame) -> bytes:
    """Serialise a frame to its wire form (Arrow IPC stream, one record batch).

    Raises
    ------
    FrameError
        If the frame would not pass :func:`decode_frame` (so a producer fails early).
    """
    samples = np.ascontiguousarray(frame.samples)
    arrow_type = pa.from_numpy_dtype(samples.dtype)
    if arrow_type not in _SAMPLE_TYPES:
        raise FrameError(
            RejectReason.BAD_SCHEMA, f"samples must be float32 or int16, got {samples.dtype}"
        )
    if samples.ndim != 2:
        raise FrameError(
            RejectReason.BAD_SIZE, f"samples must be 2-D (traces, samples), got {samples.shape}"
        )
    n, ns = samples.shape
    columns = [_encode_column(frame, name, arrow, n) for name, arrow in _COLUMNS.items()]
    columns.append(pa.FixedSizeListArray.from_arrays(pa.array(samples.reshape(-1)), ns))
    metadata = {
        "scancloud.kind": FRAME_KIND,
        "scancloud.version": str(FRAME_VERSION),
        "survey": frame.survey,
        "cart": frame.cart,
        "first_seq": str(int(frame.seq[0])) if n else "0",
        **{name: repr(float(getattr(frame, name))) for name in _HEADER_FLOATS},
    }
    schema = pa.schema(
        [pa.field(name, t, nullable=False) for name, t in _COLUMNS.items()]
        + [pa.field("samples", pa.list_(pa.field("item", arrow_type, nullable=False), ns), False)],
        metadata=metadata,
    )
    batch = pa.RecordBatch.from_arrays(columns, schema=schema)
    sink = pa.BufferOutputStream()
    with pa.ipc.new_stream(sink, schema) as writer:
        writer.write_batch(batch)
    payload = sink.getvalue().to_pybytes()
    decode_frame(payload)  # a producer learns at once what the ingest would refuse
    return payload


def _encode_column(frame: AscanFrame, name: str, arrow: pa.DataType, n: int) -> pa.Array:
    """One per-trace column, refusing values that the cast would wrap or truncate."""
    values = np.asarray(getattr(frame, name))
    if values.shape != (n,):
        raise FrameError(
            RejectReason.BAD_SIZE, f"column {name} has shape {values.shape}, expected ({n},)"
        )
    target = np.dtype(arrow.to_pandas_dtype())
    if target.kind in "iu":
        info = np.iinfo(target)
        if values.dtype.kind not in "iub" or (
            n and (values.min() < info.min or values.max() > info.max)
        ):
            raise FrameError(
                RejectReason.BAD_HEADER,
                f"column {name} must hold integers in {info.min}..{info.max}",
            )
    return pa.array(values.astype(target, copy=False), type=arrow)


# flatbuffer field ids of the IPC metadata (format/Message.fbs): Message.header,
# DictionaryBatch.data, RecordBatch.buffers and RecordBatch.compression
_MESSAGE_HEADER, _DICTIONARY_DATA, _BATCH_BUFFERS, _BATCH_COMPRESSION = 2, 1, 2, 3


def _fb_table(buf: memoryview, pos: int) -> int:
    """Position of the table (or vector) an offset at ``pos`` points to."""
    return pos + struct.unpack_from("<I", buf, pos)[0]


def _fb_field(buf: memoryview, table: int, field: int) -> int | None:
    """Position of field ``field`` of the flatbuffer table at ``table``; None when absent."""
    vtable = table - struct.unpack_from("<i", buf, table)[0]
    if 4 + 2 * field >= struct.unpack_from("<H", buf, vtable)[0]:
        return None
    offset = struct.unpack_from("<H", buf, vtable + 4 + 2 * field)[0]
    return table + offset if offset else None


def _decoded_body_bytes(message: pa.ipc.Message) -> int:
    """Bytes the body of an IPC message takes once decompressed (its own size if it is not).

    A compressed buffer starts with its decompressed length (int64, -1: stored as is).
    """
    body = message.body
    if body is None or message.type not in ("record batch", "dictionary"):
        return 0
    meta = memoryview(message.metadata)
    batch = _fb_table(meta, _fb_field(meta, _fb_table(meta, 0), _MESSAGE_HEADER))
    if message.type == "dictionary":
        batch = _fb_table(meta, _fb_field(meta, batch, _DICTIONARY_DATA))
    buffers = _fb_field(meta, batch, _BATCH_BUFFERS)
    if _fb_field(meta, batch, _BATCH_COMPRESSION) is None or buffers is None:
        return body.size
    vector, data = _fb_table(meta, buffers), memoryview(body)
    total = 0
    for i in range(struct.unpack_from("<I", meta, vector)[0]):
        offset, length = struct.unpack_from("<qq", meta, vector + 4 + 16 * i)
        if length >= 8:
            size = struct.unpack_from("<q", data, offset)[0]
            total += length - 8 if size == -1 else max(size, 0)  # < -1: refused by Arrow
    return total


def _decoded_bytes(payload: bytes | memoryview) -> int:
    """Bytes the messages of a stream take once decompressed, read before decompressing any."""
    try:
        messages = pa.ipc.MessageReader.open_stream(pa.py_buffer(payload))
        return sum(_decoded_body_bytes(message) for message in messages)
    except (pa.ArrowException, OSError, ValueError, TypeError, struct.error) as exc:
        raise FrameError(
            RejectReason.MALFORMED, f"not a readable Arrow IPC stream ({exc})"
        ) from None


def _read_batch(payload: bytes | memoryview) -> pa.RecordBatch:
    if len(payload) > MAX_FRAME_BYTES:
        raise FrameError(
            RejectReason.BAD_SIZE, f"frame of {len(payload)} bytes exceeds {MAX_FRAME_BYTES}"
        )
    decoded = _decoded_bytes(payload)  # a compressed body must not decompress past the limit
    if decoded > MAX_FRAME_BYTES:
        raise FrameError(
            RejectReason.BAD_SIZE, f"frame decompresses to {decoded} bytes, over {MAX_FRAME_BYTES}"
        )
    try:
        reader = pa.ipc.open_stream(pa.py_buffer(payload))
        batch = reader.read_next_batch()
        # the reader trusts the lengths in the metadata; a batch whose buffers are shorter
        # than its lengths claim would be read past its end
        batch.validate(full=True)
        try:
            reader.read_next_batch()
        except StopIteration:
            return batch
    except StopIteration:
        raise FrameError(RejectReason.MALFORMED, "Arrow stream holds no record batch") from None
    except (pa.ArrowInvalid, pa.ArrowException, OSError, ValueError) as exc:
        raise FrameError(
            RejectReason.MALFORMED, f"not a readable Arrow IPC stream ({exc})"
        ) from None
    raise FrameError(RejectReason.MALFORMED, "a frame carries exactly one record batch")


def _header(batch: pa.RecordBatch) -> dict[str, str]:
    raw = batch.schema.metadata or {}
    meta = {k.decode("utf-8", "replace"): v.decode("utf-8", "replace") for k, v in raw.items()}
    if meta.get("scancloud.kind") != FRAME_KIND:
        raise FrameError(
            RejectReason.NOT_A_FRAME, f"schema metadata scancloud.kind must be {FRAME_KIND!r}"
        )
    if meta.get("scancloud.version") != str(FRAME_VERSION):
        raise FrameError(
            RejectReason.UNSUPPORTED_VERSION,
            f"frame version {meta.get('scancloud.version')!r}; "
            f"this ingest reads version {FRAME_VERSION}",
        )
    return meta


def _header_floats(meta: dict[str, str]) -> dict[str, float]:
    values = {}
    for name in _HEADER_FLOATS:
        try:
            values[name] = float(meta[name])
        except (KeyError, ValueError):
            raise FrameError(
                RejectReason.BAD_HEADER, f"header {name} missing or not a number"
            ) from None
        if not math.isfinite(values[name]):
            raise FrameError(RejectReason.BAD_HEADER, f"header {name} is not finite")
    if values["dt_ns"] <= 0 or values["antenna_freq_hz"] <= 0 or values["antenna_offset_m"] < 0:
        raise FrameError(
            RejectReason.BAD_HEADER, "dt_ns and antenna_freq_hz must be > 0, antenna_offset_m >= 0"
        )
    return values


def _column(batch: pa.RecordBatch, name: str, arrow_type: pa.DataType) -> np.ndarray:
    col = batch.column(name) if name in batch.schema.names else None
    if col is None or col.type != arrow_type:
        found = None if col is None else col.type
        raise FrameError(
            RejectReason.BAD_SCHEMA, f"column {name} must be {arrow_type}, found {found}"
        )
    if col.null_count:
        raise FrameError(RejectReason.BAD_SCHEMA, f"column {name} holds nulls")
    return col.to_numpy(zero_copy_only=False)


def _samples(batch: pa.RecordBatch) -> np.ndarray:
    col = batch.column("samples") if "samples" in batch.schema.names else None
    if (
        col is None
        or not pa.types.is_fixed_size_list(col.type)
        or col.type.value_type not in _SAMPLE_TYPES
    ):
        raise FrameError(
            RejectReason.BAD_SCHEMA, "column samples must be fixed_size_list<float32|int16>"
        )
    ns = col.type.list_size
    if not MIN_SAMPLES <= ns <= MAX_SAMPLES:
        raise FrameError(
            RejectReason.BAD_SIZE, f"{ns} samples per trace; allowed {MIN_SAMPLES}..{MAX_SAMPLES}"
        )
    # Arrow lets the child run longer than n * ns; the frame's samples are the first n * ns
    values = col.values.slice(col.offset * ns, len(col) * ns)
    if col.null_count or values.null_count:
        raise FrameError(RejectReason.BAD_SCHEMA, "column samples holds nulls")
    return values.to_numpy(zero_copy_only=False).reshape(len(col), ns)


def decode_frame(payload: bytes | memoryview) -> AscanFrame:
    """Decode and validate a frame.

    Parameters
    ----------
    payload : bytes or memoryview
        The wire form made by :func:`encode_frame` or by any Arrow producer that follows
        ``docs/frames.md``.

    Returns
    -------
    AscanFrame
        Arrays view the payload's memory where Arrow allows (no copy of the samples).

    Raises
    ------
    FrameError
        With the :class:`RejectReason` and a message that says what is wrong.
    """
    batch = _read_batch(payload)
    meta = _header(batch)
    n = batch.num_rows
    if not 1 <= n <= MAX_TRACES:
        raise FrameError(RejectReason.BAD_SIZE, f"{n} traces in a frame; allowed 1..{MAX_TRACES}")
    try:
        survey, cart = (
            check_id(meta.get("survey", ""), "survey"),
            check_id(meta.get("cart", ""), "cart"),
        )
    except InvalidIdError as exc:
        raise FrameError(RejectReason.BAD_HEADER, str(exc)) from None
    floats = _header_floats(meta)
    cols = {name: _column(batch, name, t) for name, t in _COLUMNS.items()}
    samples = _samples(batch)
    if not 0 <= floats["time_zero_sample"] < samples.shape[1]:
        raise FrameError(RejectReason.BAD_HEADER, "time_zero_sample must lie inside the trace")
    seq = cols["seq"]
    if seq[0] < 0 or (n > 1 and not np.all(np.diff(seq) > 0)):
        raise FrameError(RejectReason.BAD_SEQUENCE, "seq must be >= 0 and strictly increasing")
    if meta.get("first_seq") != str(int(seq[0])):
        raise FrameError(
            RejectReason.BAD_SEQUENCE,
            f"header first_seq {meta.get('first_seq')!r} != seq[0] {seq[0]}",
        )
    if np.any(cols["stacks"] < 1):
        raise FrameError(RejectReason.BAD_HEADER, "stacks must be >= 1")
    for name in ("t_s", "x_m", "y_m", "heading_rad"):
        if not np.isfinite(cols[name]).all():
            raise FrameError(RejectReason.NON_FINITE, f"column {name} holds NaN or Inf")
    if samples.dtype.kind == "f" and not np.isfinite(samples).all():
        bad = int(np.flatnonzero(~np.isfinite(samples).all(axis=1))[0])
        raise FrameError(RejectReason.NON_FINITE, f"samples of seq {seq[bad]} hold NaN or Inf")
    return AscanFrame(survey=survey, cart=cart, **floats, samples=samples, **cols)
