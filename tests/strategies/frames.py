"""Hypothesis strategies of A-scan frames the ingest must refuse, each tagged with its reason.

Every bad frame starts as a small valid frame (:func:`frame_parts`: random sizes, sample type,
sequence numbers and header values) written by hand with the layout of ``schemas.frames``
(:mod:`tests.strategies.arrow_ipc`), then takes exactly one defect, so the reason it must get
is known: ``decode_frame`` checks a frame in a fixed order and stops at the first defect.
Two reasons are the ingest's, not the decoder's: ``key_mismatch`` (a frame published on
another cart's key) and ``unknown_survey``; those frames decode.

:func:`bad_frames` draws one of :data:`DEFECTS`; :func:`examples` draws many, deterministically.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from functools import cache

import numpy as np
import pyarrow as pa
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from schemas.frames import (
    FRAME_KIND,
    FRAME_VERSION,
    MAX_FRAME_BYTES,
    MAX_SAMPLES,
    MAX_TRACES,
    MIN_SAMPLES,
    RejectReason,
)
from schemas.ids import ID_PATTERN
from tests.strategies.arrow_ipc import BatchLayout, samples_type, write_stream

INGEST_REASONS = frozenset({RejectReason.KEY_MISMATCH, RejectReason.UNKNOWN_SURVEY})
"""Reasons given after decoding (by the ingest pipeline): these frames decode."""
COLUMNS = ("seq", "t_s", "x_m", "y_m", "heading_rad", "stacks")
_TYPES = {
    "seq": pa.int64(),
    "t_s": pa.float64(),
    "x_m": pa.float64(),
    "y_m": pa.float64(),
    "heading_rad": pa.float32(),
    "stacks": pa.uint16(),
}
_FLOAT_COLUMNS = ("t_s", "x_m", "y_m", "heading_rad")
_HEADER_FLOATS = ("dt_ns", "time_zero_sample", "antenna_freq_hz", "antenna_offset_m")
_OTHER_TYPES = (
    pa.int8(),
    pa.int16(),
    pa.int32(),
    pa.int64(),
    pa.uint8(),
    pa.uint16(),
    pa.uint64(),
    pa.float16(),
    pa.float32(),
    pa.float64(),
    pa.bool_(),
    pa.string(),
    pa.timestamp("s"),
)
_ID_RE = re.compile(ID_PATTERN.removeprefix("^").removesuffix("$"))  # as check_id reads it
_TEXT = st.characters(codec="utf-8")  # what schema metadata (UTF-8) can hold
_EOS_BYTES = 8  # the end-of-stream marker: a stream cut just before it is still whole


@dataclass(frozen=True)
class BadFrame:
    """A payload the ingest must refuse, the reason it must give and the key it goes on.

    Attributes
    ----------
    payload : bytes
        The frame (or what pretends to be one).
    reason : RejectReason
        The reason the ingest must reject it with.
    survey, cart : str
        Of the key to publish it on (``ascan_key(survey, cart)``).
    defect : str
        Which defect of :data:`DEFECTS` it has (a label, for counting).
    """

    payload: bytes = field(repr=False)
    reason: RejectReason
    survey: str
    cart: str
    defect: str

    @property
    def decodes(self) -> bool:
        """True for frames that ``decode_frame`` accepts and the ingest then refuses."""
        return self.reason in INGEST_REASONS


@dataclass(frozen=True)
class Target:
    """Where bad frames go: the survey and cart of the key, surveys that do not exist."""

    survey: str
    cart: str
    unknown_surveys: tuple[str, ...]
    huge: bool = False
    """Draw the multi-megabyte defects too (more than MAX_TRACES traces)."""


@dataclass(frozen=True)
class FrameParts:
    """A valid frame before it is written: its columns and schema metadata.

    ``samples`` is (n, ns) float32 or int16; the other columns (n,) of their frame types.
    """

    columns: dict[str, np.ndarray]
    samples: np.ndarray
    meta: dict[str, str] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return int(self.samples.shape[0])

    @property
    def ns(self) -> int:
        return int(self.samples.shape[1])

    def arrays(self) -> dict[str, pa.Array]:
        """The frame's Arrow columns, in the order of ``docs/frames.md``."""
        out = {name: pa.array(self.columns[name], type=_TYPES[name]) for name in COLUMNS}
        out["samples"] = samples_array(self.samples)
        return out

    def payload(self) -> bytes:
        return write_stream(self.arrays(), self.meta)

    def with_columns(self, **columns: np.ndarray) -> FrameParts:
        return replace(self, columns={**self.columns, **columns})

    def with_meta(self, **changes: str | None) -> FrameParts:
        """Metadata entries replaced (None removes one)."""
        meta = {**self.meta, **changes}
        return replace(self, meta={k: v for k, v in meta.items() if v is not None})


def samples_array(samples: np.ndarray) -> pa.Array:
    """(n, ns) samples as the frame's ``fixed_size_list`` column (any numpy dtype)."""
    n, ns = samples.shape
    values = pa.array(np.ascontiguousarray(samples).reshape(-1))
    if ns == 0:  # from_arrays cannot infer n from an empty child
        return pa.Array.from_buffers(samples_type(values.type, 0), n, [None], children=[values])
    return pa.FixedSizeListArray.from_arrays(values, type=samples_type(values.type, ns))


def _rng(draw: st.DrawFn) -> np.random.Generator:
    return np.random.default_rng(draw(st.integers(0, 2**32 - 1)))


def _samples(rng: np.random.Generator, n: int, ns: int, dtype: type) -> np.ndarray:
    if dtype is np.int16:
        return rng.integers(-32768, 32768, (n, ns), dtype=np.int16)
    return rng.standard_normal((n, ns)).astype(np.float32)


@st.composite
def frame_parts(
    draw: st.DrawFn,
    survey: str,
    cart: str,
    *,
    n: int | None = None,
    ns: int | None = None,
    dtype: type | None = None,
) -> FrameParts:
    """A small valid frame of ``survey``/``cart`` (1-6 traces of 8-48 samples unless given)."""
    n = draw(st.integers(1, 6)) if n is None else n
    ns = draw(st.integers(MIN_SAMPLES, 48)) if ns is None else ns
    dtype = draw(st.sampled_from([np.float32, np.int16])) if dtype is None else dtype
    rng = _rng(draw)
    seq = draw(st.integers(0, 2**40)) + np.cumsum(rng.integers(1, 4, n)) - 1
    columns = {
        "seq": seq.astype(np.int64),
        "t_s": 1.8e9 + np.cumsum(rng.random(n)),
        "x_m": rng.uniform(-1e3, 1e3, n),
        "y_m": rng.uniform(-1e3, 1e3, n),
        "heading_rad": rng.uniform(-np.pi, np.pi, n).astype(np.float32),
        "stacks": rng.integers(1, 65536, n).astype(np.uint16),
    }
    meta = {
        "scancloud.kind": FRAME_KIND,
        "scancloud.version": str(FRAME_VERSION),
        "survey": survey,
        "cart": cart,
        "first_seq": str(int(seq[0])) if n else "0",
        "dt_ns": repr(draw(st.floats(1e-3, 10.0))),
        "time_zero_sample": repr(draw(st.floats(0.0, float(ns), exclude_max=True))),
        "antenna_freq_hz": repr(draw(st.floats(1e7, 1e10))),
        "antenna_offset_m": repr(draw(st.floats(0.0, 2.0))),
    }
    return FrameParts(columns, _samples(rng, n, ns, dtype), meta)


def _as_type(values: np.ndarray, arrow: pa.DataType) -> pa.Array:
    """``values`` as an array of another type (numbers wrap or round; it only must be read)."""
    if pa.types.is_string(arrow):
        return pa.array([str(v) for v in values], type=arrow)
    if pa.types.is_boolean(arrow):
        return pa.array(values != 0)
    if pa.types.is_timestamp(arrow):
        return pa.array(values.astype(np.int64), type=arrow)
    with np.errstate(all="ignore"):
        return pa.array(values.astype(arrow.to_pandas_dtype()), type=arrow)


# -- the defects: (draw, a valid frame, target) -> (payload, reason) -------------------------

Defect = Callable[[st.DrawFn, FrameParts, Target], tuple[bytes, RejectReason]]
_M, _N, _V = RejectReason.MALFORMED, RejectReason.NOT_A_FRAME, RejectReason.UNSUPPORTED_VERSION
_SCH, _SZ, _H = RejectReason.BAD_SCHEMA, RejectReason.BAD_SIZE, RejectReason.BAD_HEADER
_NF, _SQ = RejectReason.NON_FINITE, RejectReason.BAD_SEQUENCE
_SAMPLE_TYPES = (pa.float32(), pa.int16())


def _truncated(draw, parts, _t):
    whole = parts.payload()
    cut = draw(st.integers(0, len(whole) - 1).filter(lambda k: k != len(whole) - _EOS_BYTES))
    return whole[:cut], _M


def _random_bytes(draw, _p, _t):
    return draw(st.binary(max_size=4096)), _M


def _garbage_after_schema(draw, parts, _t):
    whole = parts.payload()
    return whole[: BatchLayout.of(whole).schema_end] + draw(st.binary(max_size=512)), _M


def _no_batch(draw, parts, _t):
    return write_stream(parts.arrays(), parts.meta, batches=0), _M


def _two_batches(draw, parts, _t):
    return write_stream(parts.arrays(), parts.meta, batches=draw(st.integers(2, 4))), _M


def _column_length_lies(draw, parts, _t):
    """One array's length (or the batch's) differs from the others'."""
    layout = BatchLayout.of(parts.payload())
    i = draw(st.integers(-1, len(layout.node_at) - 1))
    at, right = (layout.length_at, parts.n) if i < 0 else (layout.node_at[i], layout.node(i)[0])
    value = draw(st.integers(0, 2**40).filter(lambda v: v != right))
    return layout.patched({at: value}), _M


def _more_rows_than_body(draw, parts, _t):
    """The metadata claims more traces than the body holds (the batch and every array)."""
    layout = BatchLayout.of(parts.payload())
    m = draw(st.integers(parts.n + 1, 2**40 // max(parts.ns, 1)))
    changes = {layout.length_at: m} | {at: m for at in layout.node_at[:-1]}
    return layout.patched(changes | {layout.node_at[-1]: m * parts.ns}), _M


def _buffer_too_short(draw, parts, _t):
    layout = BatchLayout.of(parts.payload())
    data = [i for i in range(len(layout.buffer_at)) if layout.buffer(i)[1] > 0]
    i = draw(st.sampled_from(data))
    short = draw(st.integers(0, layout.buffer(i)[1] - 1))
    return layout.patched({layout.buffer_at[i] + 8: short}), _M


def _null_count_lies(draw, parts, _t):
    """An array claims nulls but carries no validity bitmap."""
    layout = BatchLayout.of(parts.payload())
    i = draw(st.integers(0, len(layout.node_at) - 1))
    nulls = draw(st.integers(1, layout.node(i)[0]))
    return layout.patched({layout.node_at[i] + 8: nulls}), _M


def _compressed_size_lies(draw, parts, _t):
    """A zstd frame whose buffer claims to decompress past MAX_FRAME_BYTES."""
    layout = BatchLayout.of(write_stream(parts.arrays(), parts.meta, compression="zstd"))
    data = [i for i in range(len(layout.buffer_at)) if layout.buffer(i)[1] >= 8]
    offset = layout.buffer(draw(st.sampled_from(data)))[0]
    claim = draw(st.integers(MAX_FRAME_BYTES + 1, 2**62))
    return layout.patched({layout.body_at + offset: claim}), _SZ


def _other_arrow_stream(draw, _p, _t):
    rows = draw(st.integers(0, 5))
    names = draw(st.lists(st.text(_TEXT, max_size=8), min_size=1, max_size=4, unique=True))
    rng = _rng(draw)
    arrays = {
        name: _as_type(rng.integers(-1000, 1000, rows), draw(st.sampled_from(_OTHER_TYPES)))
        for name in names
    }
    texts = st.text(_TEXT, max_size=16)
    meta = draw(
        st.none()
        | st.dictionaries(texts, texts, max_size=4).filter(
            lambda m: m.get("scancloud.kind") != FRAME_KIND
        )
    )
    return write_stream(arrays, meta), _N


def _kind(draw, parts, _t):
    kind = draw(st.none() | st.text(_TEXT, max_size=20).filter(lambda k: k != FRAME_KIND))
    return parts.with_meta(**{"scancloud.kind": kind}).payload(), _N


def _version(draw, parts, _t):
    others = st.sampled_from(["0", "2", "99", "1.0", " 1", "01", "v1", "\uff11", "-1"])
    version = draw(st.none() | others | st.text(_TEXT, max_size=8).filter(lambda v: v != "1"))
    return parts.with_meta(**{"scancloud.version": version}).payload(), _V


def _version_not_utf8(draw, parts, _t):
    meta: dict = {**parts.meta, "scancloud.version": b"\xff" + draw(st.binary(max_size=4))}
    return write_stream(parts.arrays(), meta), _V


def _wrong_column_type(draw, parts, _t):
    name = draw(st.sampled_from(COLUMNS))
    other = draw(st.sampled_from([t for t in _OTHER_TYPES if t != _TYPES[name]]))
    arrays = parts.arrays()
    arrays[name] = _as_type(parts.columns[name], other)
    return write_stream(arrays, parts.meta), _SCH


def _missing_column(draw, parts, _t):
    arrays = parts.arrays()
    del arrays[draw(st.sampled_from([*COLUMNS, "samples"]))]
    return write_stream(arrays, parts.meta), _SCH


def _wrong_samples_type(draw, parts, _t):
    arrays = parts.arrays()
    flat = parts.samples.reshape(-1)
    shape = draw(st.sampled_from(["fixed", "list", "large_list", "flat", "nested"]))
    if shape == "fixed":
        other = draw(st.sampled_from([t for t in _OTHER_TYPES if t not in _SAMPLE_TYPES]))
        arrays["samples"] = pa.FixedSizeListArray.from_arrays(_as_type(flat, other), parts.ns)
    elif shape in ("list", "large_list"):
        make = pa.list_ if shape == "list" else pa.large_list
        value_type = pa.from_numpy_dtype(flat.dtype)
        arrays["samples"] = pa.array(list(parts.samples), type=make(value_type))
    elif shape == "flat":
        arrays["samples"] = pa.array(parts.samples[:, 0])
    else:  # one trace per row, as a list of one-sample lists
        inner = pa.FixedSizeListArray.from_arrays(pa.array(flat), 1)
        arrays["samples"] = pa.FixedSizeListArray.from_arrays(inner, parts.ns)
    return write_stream(arrays, parts.meta), _SCH


def _nulls_in_column(draw, parts, _t):
    name = draw(st.sampled_from(COLUMNS))
    mask = np.zeros(parts.n, bool)
    mask[draw(st.integers(0, parts.n - 1))] = True
    arrays = parts.arrays()
    arrays[name] = pa.array(parts.columns[name], type=_TYPES[name], mask=mask)
    return write_stream(arrays, parts.meta), _SCH


def _nulls_in_samples(draw, parts, _t):
    arrays = parts.arrays()
    flat = parts.samples.reshape(-1)
    t = samples_type(pa.from_numpy_dtype(flat.dtype), parts.ns)
    if draw(st.booleans()):  # a null sample
        mask = np.zeros(flat.size, bool)
        mask[draw(st.integers(0, flat.size - 1))] = True
        values = pa.array(flat, mask=mask)
        arrays["samples"] = pa.FixedSizeListArray.from_arrays(values, parts.ns)
    else:  # a null trace
        mask = pa.array(np.arange(parts.n) == draw(st.integers(0, parts.n - 1)))
        arrays["samples"] = pa.FixedSizeListArray.from_arrays(pa.array(flat), type=t, mask=mask)
    return write_stream(arrays, parts.meta), _SCH


def _zero_traces(draw, parts, _t):
    arrays = {name: a.slice(0, 0) for name, a in parts.arrays().items()}
    return write_stream(arrays, parts.meta), _SZ


def _too_few_samples(draw, parts, _t):
    ns = draw(st.integers(0, MIN_SAMPLES - 1))
    return replace(parts, samples=parts.samples[:, :ns]).payload(), _SZ


def _too_many_samples(draw, parts, target):
    """One or two traces (one unless ``target.huge``) longer than MAX_SAMPLES; int16: small."""
    ns = draw(st.integers(MAX_SAMPLES + 1, MAX_SAMPLES + 64))
    n = draw(st.integers(1, 2)) if target.huge else 1
    bigger = draw(frame_parts(target.survey, target.cart, n=n, ns=ns, dtype=np.int16))
    return bigger.payload(), _SZ


def _too_many_traces(draw, parts, target):
    n = draw(st.integers(MAX_TRACES + 1, MAX_TRACES + 4))
    bigger = draw(frame_parts(target.survey, target.cart, n=n, ns=MIN_SAMPLES, dtype=np.int16))
    return bigger.payload(), _SZ


def _bad_id(draw, parts, _t):
    which = draw(st.sampled_from(["survey", "cart"]))
    known_bad = st.sampled_from(["", "a/b", "*", "**", "$x", "a b", "-lead", "x" * 65, "é"])
    value = draw(
        st.none()
        | known_bad
        | st.text(_TEXT, max_size=70).filter(lambda v: not _ID_RE.fullmatch(v))
    )
    return parts.with_meta(**{which: value}).payload(), _H


def _bad_header_float(draw, parts, _t):
    name = draw(st.sampled_from(_HEADER_FLOATS))
    not_numbers = st.sampled_from(["", "abc", "1,5", "0x10", "--1", "1e", "one"])
    non_finite = st.sampled_from(["nan", "NaN", "inf", "-inf", "Infinity", "1e999", "-1e400"])
    value = draw(st.none() | not_numbers | non_finite | _out_of_range(name, parts.ns))
    return parts.with_meta(**{name: value}).payload(), _H


def _out_of_range(name: str, ns: int) -> st.SearchStrategy[str]:
    finite = {"allow_nan": False, "allow_infinity": False}
    # not -0.0 (nor 0.0, which Hypothesis 6.173 draws for floats(...).filter(lambda v: v < 0))
    negative = st.floats(max_value=-math.ulp(0.0), **finite)
    if name == "time_zero_sample":
        outside = negative | st.floats(min_value=float(ns), **finite)
    elif name == "antenna_offset_m":
        outside = negative
    else:  # dt_ns, antenna_freq_hz: > 0
        outside = st.floats(max_value=0.0, **finite)
    return outside.map(repr)


def _zero_stacks(draw, parts, _t):
    stacks = parts.columns["stacks"].copy()
    stacks[draw(st.lists(st.integers(0, parts.n - 1), min_size=1))] = 0
    return parts.with_columns(stacks=stacks).payload(), _H


_NON_FINITE = st.sampled_from([math.nan, math.inf, -math.inf])


def _non_finite_samples(draw, parts, target):
    samples = parts.samples.astype(np.float32)
    cells = st.tuples(st.integers(0, parts.n - 1), st.integers(0, parts.ns - 1))
    for i, j in draw(st.lists(cells, min_size=1, max_size=4)):
        samples[i, j] = draw(_NON_FINITE)
    return replace(parts, samples=samples).payload(), _NF


def _non_finite_column(draw, parts, _t):
    name = draw(st.sampled_from(_FLOAT_COLUMNS))
    values = parts.columns[name].copy()
    for i in draw(st.lists(st.integers(0, parts.n - 1), min_size=1, max_size=3)):
        values[i] = draw(_NON_FINITE)
    return parts.with_columns(**{name: values}).payload(), _NF


def _seq_not_increasing(draw, parts, target):
    if parts.n < 2:
        parts = draw(frame_parts(target.survey, target.cart, n=draw(st.integers(2, 6))))
    seq = parts.columns["seq"].copy()
    i = draw(st.integers(1, parts.n - 1))
    seq[i] = seq[i - 1] - draw(st.integers(0, 1000))
    return parts.with_columns(seq=seq).payload(), _SQ


def _seq_negative(draw, parts, _t):
    seq = parts.columns["seq"].copy()
    seq[0] = draw(st.integers(-(2**63), -1))
    return parts.with_columns(seq=seq).with_meta(first_seq=str(int(seq[0]))).payload(), _SQ


def _first_seq_mismatch(draw, parts, _t):
    right = str(int(parts.columns["seq"][0]))
    padded = st.sampled_from([f" {right}", f"0{right}", f"+{right}", f"{right}.0"])
    wrong = st.none() | st.integers().map(str) | padded
    return parts.with_meta(first_seq=draw(wrong.filter(lambda v: v != right))).payload(), _SQ


def _other_id(draw: st.DrawFn, not_this: str) -> str:
    return draw(st.from_regex(_ID_RE, fullmatch=True).filter(lambda v: v != not_this))


def _key_mismatch(draw, parts, target):
    which = draw(st.sampled_from(["survey", "cart"]))
    other = _other_id(draw, getattr(target, which))
    return parts.with_meta(**{which: other}).payload(), RejectReason.KEY_MISMATCH


def _unknown_survey(draw, parts, target):
    # published on the unknown survey's own key (see bad_frames), so the key matches
    return parts.with_meta(survey=target.survey).payload(), RejectReason.UNKNOWN_SURVEY


DEFECTS: dict[str, Defect] = {
    "truncated": _truncated,
    "random_bytes": _random_bytes,
    "garbage_after_schema": _garbage_after_schema,
    "no_batch": _no_batch,
    "two_batches": _two_batches,
    "column_length_lies": _column_length_lies,
    "more_rows_than_body": _more_rows_than_body,
    "buffer_too_short": _buffer_too_short,
    "null_count_lies": _null_count_lies,
    "other_arrow_stream": _other_arrow_stream,
    "kind": _kind,
    "version": _version,
    "version_not_utf8": _version_not_utf8,
    "wrong_column_type": _wrong_column_type,
    "missing_column": _missing_column,
    "wrong_samples_type": _wrong_samples_type,
    "nulls_in_column": _nulls_in_column,
    "nulls_in_samples": _nulls_in_samples,
    "zero_traces": _zero_traces,
    "too_few_samples": _too_few_samples,
    "too_many_samples": _too_many_samples,
    "too_many_traces": _too_many_traces,
    "compressed_size_lies": _compressed_size_lies,
    "bad_id": _bad_id,
    "bad_header_float": _bad_header_float,
    "zero_stacks": _zero_stacks,
    "non_finite_samples": _non_finite_samples,
    "non_finite_column": _non_finite_column,
    "seq_not_increasing": _seq_not_increasing,
    "seq_negative": _seq_negative,
    "first_seq_mismatch": _first_seq_mismatch,
    "key_mismatch": _key_mismatch,
    "unknown_survey": _unknown_survey,
}
"""Every defect, by name; the first defect ``decode_frame`` meets decides the reason."""
HUGE_DEFECTS = frozenset({"too_many_traces"})
"""Defects of several megabytes: drawn only for a :class:`Target` with ``huge``."""


@st.composite
def bad_frames(draw: st.DrawFn, target: Target, defects: Sequence[str] | None = None) -> BadFrame:
    """One bad frame: a valid small frame of ``target`` with one defect of ``defects``.

    ``defects`` defaults to every one of :data:`DEFECTS` (less :data:`HUGE_DEFECTS` unless
    ``target.huge``). Hypothesis favours the first of a list, so a test that wants each
    defect as often draws one defect at a time.
    """
    if defects is None:
        defects = [d for d in DEFECTS if target.huge or d not in HUGE_DEFECTS]
    defect = draw(st.sampled_from(defects))
    if defect == "unknown_survey":
        target = replace(target, survey=draw(st.sampled_from(target.unknown_surveys)))
    parts = draw(frame_parts(target.survey, target.cart))
    payload, reason = DEFECTS[defect](draw, parts, target)
    return BadFrame(payload, reason, target.survey, target.cart, defect)


@cache
def oversized_compressed_frame(survey: str, cart: str) -> bytes:
    """A zstd frame of ~10 KB that decompresses past MAX_FRAME_BYTES (rejected ``bad_size``).

    2049 traces of 65,536 int16 zeros: 268.6 MB once decompressed, over the 256 MiB limit,
    yet each size alone is allowed. The zeros come from ``np.zeros`` (pages never written),
    so building it costs little memory.
    """
    n, ns = MAX_FRAME_BYTES // (2 * MAX_SAMPLES) + 1, MAX_SAMPLES
    seq = np.arange(n, dtype=np.int64)
    columns = {
        "seq": pa.array(seq),
        "t_s": pa.array(1.8e9 + seq * 1e-3),
        "x_m": pa.array(seq * 0.01),
        "y_m": pa.array(np.zeros(n)),
        "heading_rad": pa.array(np.zeros(n, np.float32)),
        "stacks": pa.array(np.ones(n, np.uint16)),
        "samples": samples_array(np.zeros((n, ns), np.int16)),
    }
    meta = {
        "scancloud.kind": FRAME_KIND,
        "scancloud.version": str(FRAME_VERSION),
        "survey": survey,
        "cart": cart,
        "first_seq": "0",
        "dt_ns": "0.1",
        "time_zero_sample": "16.0",
        "antenna_freq_hz": "500000000.0",
        "antenna_offset_m": "0.1",
    }
    return write_stream(columns, meta, compression="zstd")


def examples(strategy: st.SearchStrategy, n: int) -> list:
    """``n`` examples of ``strategy``, the same ones on every run.

    Hypothesis draws them in its generate phase only (no shrinking, no example database),
    seeded from this function (``derandomize``), so a run depends on nothing but the code and
    the Hypothesis version.
    """
    out: list = []

    @settings(
        max_examples=n,
        derandomize=True,
        database=None,
        deadline=None,
        phases=[Phase.generate],
        suppress_health_check=list(HealthCheck),
    )
    @given(strategy)
    def collect(example: object) -> None:
        out.append(example)

    collect()
    if len(out) < n:
        raise RuntimeError(f"Hypothesis drew {len(out)} examples, {n} were asked")
    return out[:n]
