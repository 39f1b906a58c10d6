"""Tests of schemas.frames: the one A-scan frame codec and every reason it refuses a frame."""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pyarrow as pa
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from schemas import frames
from schemas.frames import (
    MAX_SAMPLES,
    MAX_TRACES,
    MIN_SAMPLES,
    AscanFrame,
    FrameError,
    RejectReason,
    decode_frame,
    encode_frame,
)
from tests.conftest import make_frame
from tests.strategies.arrow_ipc import BatchLayout, write_stream
from tests.strategies.frames import (
    DEFECTS,
    BadFrame,
    Target,
    bad_frames,
    examples,
    frame_parts,
    oversized_compressed_frame,
)

FIELDS = [f.name for f in dataclasses.fields(AscanFrame)]


def _batch(payload: bytes) -> pa.RecordBatch:
    return pa.ipc.open_stream(pa.py_buffer(payload)).read_next_batch()


def _header_of(payload: bytes) -> dict[str, str]:
    return {k.decode(): v.decode() for k, v in _batch(payload).schema.metadata.items()}


def _ipc(arrays: dict[str, pa.Array], metadata: dict[str, str] | None) -> bytes:
    """An Arrow IPC stream of one record batch built by hand from ``arrays``."""
    schema = pa.schema([pa.field(k, v.type) for k, v in arrays.items()], metadata=metadata)
    batch = pa.RecordBatch.from_arrays(list(arrays.values()), schema=schema)
    sink = pa.BufferOutputStream()
    with pa.ipc.new_stream(sink, schema) as writer:
        writer.write_batch(batch)
    return sink.getvalue().to_pybytes()


def _craft(
    frame: AscanFrame | None = None,
    *,
    meta: dict[str, str | None] | None = None,
    columns: dict[str, pa.Array | None] | None = None,
) -> bytes:
    """A valid encoded frame with metadata entries and columns replaced (None removes one)."""
    batch = _batch(encode_frame(frame or make_frame()))
    arrays = {name: batch.column(name) for name in batch.schema.names}
    for name, array in (columns or {}).items():
        if array is None:
            del arrays[name]
        else:
            arrays[name] = array
    header = {k.decode(): v.decode() for k, v in batch.schema.metadata.items()}
    for key, value in (meta or {}).items():
        if value is None:
            del header[key]
        else:
            header[key] = value
    return _ipc(arrays, header)


def _reject(payload: bytes, reason: RejectReason, word: str) -> FrameError:
    with pytest.raises(FrameError) as info:
        decode_frame(payload)
    assert info.value.reason is reason, info.value
    assert word.lower() in info.value.message.lower(), info.value.message
    return info.value


def _refuse_encode(frame: AscanFrame, reason: RejectReason, word: str) -> None:
    with pytest.raises(FrameError) as info:
        encode_frame(frame)
    assert info.value.reason is reason, info.value
    assert word.lower() in info.value.message.lower(), info.value.message


def _assert_bit_exact(got: AscanFrame, want: AscanFrame) -> None:
    for name in FIELDS:
        a, b = getattr(got, name), getattr(want, name)
        if isinstance(b, np.ndarray):
            assert a.dtype == b.dtype, name
            assert a.shape == b.shape, name
            assert a.tobytes() == b.tobytes(), name
        else:
            assert type(a) is type(b), name
            assert a == b, name


# -- round trip ------------------------------------------------------------------------------


def test_round_trip_float32_is_bit_exact() -> None:
    rng = np.random.default_rng(1)
    n, ns = 5, 16
    samples = rng.standard_normal((n, ns)).astype(np.float32)
    samples[0, :4] = [-0.0, np.float32(1e-45), np.finfo(np.float32).max, -np.float32(1e-40)]
    frame = make_frame(
        survey="Survey_1.a-b",
        cart="c9",
        seq0=7,
        n=n,
        ns=ns,
        dt_ns=1.0 / 3.0,
        time_zero_sample=2.5,
        antenna_freq_hz=4.5e8 + 1e-3,
        antenna_offset_m=0.0,
        seq=np.array([7, 8, 10, 1000, 2**40], np.int64),
        t_s=1.8e9 + rng.random(n),
        x_m=np.array([-0.0, 0.1, 1e-300, -5.5, 123456.789]),
        y_m=rng.standard_normal(n),
        heading_rad=rng.uniform(-np.pi, np.pi, n).astype(np.float32),
        stacks=np.array([1, 2, 3, 65535, 4], np.uint16),
        samples=samples,
    )
    got = decode_frame(encode_frame(frame))
    _assert_bit_exact(got, frame)
    assert (got.n_traces, got.n_samples, got.first_seq) == (5, 16, 7)


def test_round_trip_int16_is_bit_exact() -> None:
    samples = np.array(
        [np.arange(-8, 8), [-32768, 32767, 0, -1, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12]],
        np.int16,
    )
    frame = make_frame(n=2, ns=16, time_zero_sample=0.0, samples=samples)
    got = decode_frame(encode_frame(frame))
    _assert_bit_exact(got, frame)
    assert got.samples.dtype == np.int16


def test_decode_accepts_a_memoryview() -> None:
    frame = make_frame(n=3, ns=32, time_zero_sample=1.0)
    got = decode_frame(memoryview(encode_frame(frame)))
    _assert_bit_exact(got, frame)


def test_encode_accepts_non_contiguous_samples() -> None:
    base = make_frame(n=4, ns=16, time_zero_sample=0.0)
    fortran = np.asfortranarray(base.samples)
    got = decode_frame(encode_frame(dataclasses.replace(base, samples=fortran)))
    np.testing.assert_array_equal(got.samples, base.samples)


def test_boundary_sizes_are_accepted() -> None:
    frame = make_frame(n=1, ns=MIN_SAMPLES, time_zero_sample=float(MIN_SAMPLES) - 0.5)
    got = decode_frame(encode_frame(frame))
    assert (got.n_traces, got.n_samples) == (1, MIN_SAMPLES)


# -- MALFORMED / NOT_A_FRAME / UNSUPPORTED_VERSION -------------------------------------------


@pytest.mark.parametrize("cut", [0, 8, 100, -10, -1])
def test_truncated_payload_is_malformed(cut: int) -> None:
    payload = encode_frame(make_frame())
    _reject(payload[:cut], RejectReason.MALFORMED, "Arrow")


def test_random_garbage_is_malformed() -> None:
    garbage = np.random.default_rng(3).integers(0, 256, 4096, dtype=np.uint8).tobytes()
    _reject(garbage, RejectReason.MALFORMED, "Arrow")


def test_stream_without_a_batch_is_malformed() -> None:
    schema = _batch(encode_frame(make_frame())).schema
    sink = pa.BufferOutputStream()
    with pa.ipc.new_stream(sink, schema):
        pass
    _reject(sink.getvalue().to_pybytes(), RejectReason.MALFORMED, "no record batch")


def test_stream_with_two_batches_is_malformed() -> None:
    batch = _batch(encode_frame(make_frame()))
    sink = pa.BufferOutputStream()
    with pa.ipc.new_stream(sink, batch.schema) as writer:
        writer.write_batch(batch)
        writer.write_batch(batch)
    _reject(sink.getvalue().to_pybytes(), RejectReason.MALFORMED, "exactly one")


def test_other_arrow_stream_is_not_a_frame() -> None:
    payload = _ipc({"a": pa.array([1, 2, 3])}, None)
    _reject(payload, RejectReason.NOT_A_FRAME, "scancloud.kind")
    payload = _ipc({"a": pa.array([1])}, {"scancloud.kind": "something.else"})
    _reject(payload, RejectReason.NOT_A_FRAME, "scancloud.kind")


def test_frame_without_kind_is_not_a_frame() -> None:
    _reject(_craft(meta={"scancloud.kind": None}), RejectReason.NOT_A_FRAME, "kind")


@pytest.mark.parametrize("version", ["2", "0", "1.0", ""])
def test_other_version_is_unsupported(version: str) -> None:
    err = _reject(
        _craft(meta={"scancloud.version": version}), RejectReason.UNSUPPORTED_VERSION, "version"
    )
    assert repr(version) in err.message


def test_missing_version_is_unsupported() -> None:
    _reject(_craft(meta={"scancloud.version": None}), RejectReason.UNSUPPORTED_VERSION, "None")


def test_payload_over_max_frame_bytes_is_bad_size(monkeypatch: pytest.MonkeyPatch) -> None:
    payload = encode_frame(make_frame())
    monkeypatch.setattr(frames, "MAX_FRAME_BYTES", len(payload))
    assert decode_frame(payload).n_traces == 20  # exactly at the limit passes
    monkeypatch.setattr(frames, "MAX_FRAME_BYTES", len(payload) - 1)
    err = _reject(payload, RejectReason.BAD_SIZE, "exceeds")
    assert str(len(payload)) in err.message


# -- BAD_SCHEMA ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "array"),
    [
        ("seq", pa.array(np.arange(20), type=pa.int32())),
        ("x_m", pa.array(np.zeros(20), type=pa.float32())),
        ("heading_rad", pa.array(np.zeros(20), type=pa.float64())),
        ("stacks", pa.array(np.ones(20), type=pa.int64())),
        ("t_s", pa.array([str(i) for i in range(20)])),
    ],
)
def test_column_of_wrong_type_is_bad_schema(name: str, array: pa.Array) -> None:
    err = _reject(_craft(columns={name: array}), RejectReason.BAD_SCHEMA, name)
    assert str(array.type) in err.message


@pytest.mark.parametrize("name", ["seq", "t_s", "x_m", "y_m", "heading_rad", "stacks"])
def test_missing_column_is_bad_schema(name: str) -> None:
    err = _reject(_craft(columns={name: None}), RejectReason.BAD_SCHEMA, name)
    assert "None" in err.message


def test_missing_samples_is_bad_schema() -> None:
    _reject(_craft(columns={"samples": None}), RejectReason.BAD_SCHEMA, "samples")


@pytest.mark.parametrize(
    "array",
    [
        pa.FixedSizeListArray.from_arrays(pa.array(np.zeros(20 * 256)), 256),  # float64
        pa.FixedSizeListArray.from_arrays(pa.array(np.zeros(20 * 256, np.int32)), 256),
        pa.array([np.zeros(256, np.float32)] * 20, type=pa.list_(pa.float32())),  # variable
        pa.array(np.zeros(20, np.float32)),
    ],
)
def test_samples_of_wrong_type_is_bad_schema(array: pa.Array) -> None:
    _reject(_craft(columns={"samples": array}), RejectReason.BAD_SCHEMA, "samples")


def test_encode_refuses_float64_samples() -> None:
    frame = make_frame()
    frame = dataclasses.replace(frame, samples=frame.samples.astype(np.float64))
    _refuse_encode(frame, RejectReason.BAD_SCHEMA, "float64")


def test_nulls_in_a_column_are_bad_schema() -> None:
    x = [0.02 * i for i in range(20)]
    x[4] = None
    err = _reject(
        _craft(columns={"x_m": pa.array(x, type=pa.float64())}), RejectReason.BAD_SCHEMA, "null"
    )
    assert "x_m" in err.message


def test_nulls_in_samples_are_bad_schema() -> None:
    values = pa.array([1.0] * 20 * 256, type=pa.float32()).to_pylist()
    values[300] = None
    samples = pa.FixedSizeListArray.from_arrays(pa.array(values, type=pa.float32()), 256)
    _reject(_craft(columns={"samples": samples}), RejectReason.BAD_SCHEMA, "null")


def test_null_trace_in_samples_is_bad_schema() -> None:
    values = pa.array(np.ones(20 * 256, np.float32))
    mask = pa.array([i == 7 for i in range(20)])
    samples = pa.FixedSizeListArray.from_arrays(values, 256, mask=mask)
    assert samples.null_count == 1
    _reject(_craft(columns={"samples": samples}), RejectReason.BAD_SCHEMA, "null")


# -- BAD_SIZE --------------------------------------------------------------------------------


def test_zero_traces_are_bad_size() -> None:
    frame = make_frame(n=0)
    _refuse_encode(frame, RejectReason.BAD_SIZE, "0 traces")
    batch = _batch(encode_frame(make_frame())).slice(0, 0)
    payload = _ipc(
        {k: batch.column(k) for k in batch.schema.names}, _header_of(encode_frame(make_frame()))
    )
    _reject(payload, RejectReason.BAD_SIZE, "0 traces")


def test_too_few_samples_are_bad_size() -> None:
    frame = make_frame(n=2, ns=MIN_SAMPLES - 1, time_zero_sample=0.0)
    _refuse_encode(frame, RejectReason.BAD_SIZE, f"{MIN_SAMPLES - 1} samples")


def test_too_many_samples_are_bad_size() -> None:
    # one trace of MAX_SAMPLES + 1 float32 is 256 KiB: cheap to build by hand
    ns = MAX_SAMPLES + 1
    seq = pa.array([0], type=pa.int64())
    arrays = {
        "seq": seq,
        "t_s": pa.array([0.0]),
        "x_m": pa.array([0.0]),
        "y_m": pa.array([0.0]),
        "heading_rad": pa.array([0.0], type=pa.float32()),
        "stacks": pa.array([1], type=pa.uint16()),
        "samples": pa.FixedSizeListArray.from_arrays(pa.array(np.zeros(ns, np.float32)), ns),
    }
    header = _header_of(encode_frame(make_frame()))
    _reject(_ipc(arrays, header), RejectReason.BAD_SIZE, f"{ns} samples")
    frame = make_frame(n=1, ns=ns, time_zero_sample=0.0)
    _refuse_encode(frame, RejectReason.BAD_SIZE, str(MAX_SAMPLES))


def test_too_many_traces_are_bad_size() -> None:
    n, ns = MAX_TRACES + 1, MIN_SAMPLES  # about 3 MB: cheap
    arrays = {
        "seq": pa.array(np.arange(n, dtype=np.int64)),
        "t_s": pa.array(np.zeros(n)),
        "x_m": pa.array(np.zeros(n)),
        "y_m": pa.array(np.zeros(n)),
        "heading_rad": pa.array(np.zeros(n, np.float32)),
        "stacks": pa.array(np.ones(n, np.uint16)),
        "samples": pa.FixedSizeListArray.from_arrays(pa.array(np.zeros(n * ns, np.float32)), ns),
    }
    header = _header_of(encode_frame(make_frame())) | {"time_zero_sample": "0.0"}
    _reject(_ipc(arrays, header), RejectReason.BAD_SIZE, f"{n} traces")


# -- BAD_HEADER ------------------------------------------------------------------------------


@pytest.mark.parametrize("survey", ["a/b", "*", "", "$x", "a b", "-lead", "x" * 65, "**"])
def test_bad_survey_id_is_bad_header(survey: str) -> None:
    _refuse_encode(make_frame(survey=survey), RejectReason.BAD_HEADER, "survey")
    _reject(_craft(meta={"survey": survey}), RejectReason.BAD_HEADER, "survey")


@pytest.mark.parametrize("cart", ["c/1", "c*", ""])
def test_bad_cart_id_is_bad_header(cart: str) -> None:
    _refuse_encode(make_frame(cart=cart), RejectReason.BAD_HEADER, "cart")


def test_missing_survey_is_bad_header() -> None:
    _reject(_craft(meta={"survey": None}), RejectReason.BAD_HEADER, "survey")


@pytest.mark.parametrize("dt_ns", [0.0, -0.1])
def test_non_positive_dt_is_bad_header(dt_ns: float) -> None:
    _refuse_encode(make_frame(dt_ns=dt_ns), RejectReason.BAD_HEADER, "dt_ns")


@pytest.mark.parametrize(
    ("name", "value", "word"),
    [
        ("antenna_freq_hz", 0.0, "antenna_freq_hz must be > 0"),
        ("antenna_offset_m", -0.01, "antenna_offset_m >= 0"),
        ("dt_ns", float("nan"), "dt_ns is not finite"),
        ("time_zero_sample", float("inf"), "time_zero_sample is not finite"),
    ],
)
def test_bad_header_float_is_bad_header(name: str, value: float, word: str) -> None:
    _refuse_encode(make_frame(**{name: value}), RejectReason.BAD_HEADER, word)


@pytest.mark.parametrize("text", ["abc", None])
def test_header_float_not_a_number_is_bad_header(text: str | None) -> None:
    _reject(_craft(meta={"dt_ns": text}), RejectReason.BAD_HEADER, "dt_ns")


def test_infinite_header_float_is_bad_header() -> None:
    _reject(_craft(meta={"antenna_freq_hz": "inf"}), RejectReason.BAD_HEADER, "not finite")


@pytest.mark.parametrize("t0", [-1.0, -0.001, 256.0, 300.0])
def test_time_zero_outside_the_trace_is_bad_header(t0: float) -> None:
    _refuse_encode(make_frame(ns=256, time_zero_sample=t0), RejectReason.BAD_HEADER, "time_zero")


def test_time_zero_at_last_sample_is_accepted() -> None:
    assert decode_frame(encode_frame(make_frame(ns=256, time_zero_sample=255.0))).n_samples == 256


def test_zero_stacks_are_bad_header() -> None:
    stacks = np.ones(20, np.uint16)
    stacks[11] = 0
    _refuse_encode(make_frame(stacks=stacks), RejectReason.BAD_HEADER, "stacks")


# -- NON_FINITE ------------------------------------------------------------------------------


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_samples_name_the_seq(bad: float) -> None:
    frame = make_frame(seq0=100, n=10)
    samples = frame.samples.copy()
    samples[6, 40] = bad
    samples[8, 3] = bad
    with pytest.raises(FrameError) as info:
        encode_frame(dataclasses.replace(frame, samples=samples))
    assert info.value.reason is RejectReason.NON_FINITE
    assert "seq 106" in info.value.message  # the first bad trace, by its sequence number


@pytest.mark.parametrize("name", ["t_s", "x_m", "y_m", "heading_rad"])
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_column_is_named(name: str, bad: float) -> None:
    frame = make_frame(n=5)
    values = np.array(getattr(frame, name), copy=True)
    values[2] = bad
    _refuse_encode(dataclasses.replace(frame, **{name: values}), RejectReason.NON_FINITE, name)


# -- BAD_SEQUENCE ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "seq", [[0, 1, 1, 2, 3], [0, 2, 1, 3, 4], [4, 3, 2, 1, 0], [-1, 0, 1, 2, 3]]
)
def test_bad_sequence_is_refused(seq: list[int]) -> None:
    frame = make_frame(n=5, seq=np.array(seq, np.int64))
    _refuse_encode(frame, RejectReason.BAD_SEQUENCE, "strictly increasing")


def test_gaps_in_sequence_are_accepted() -> None:
    frame = make_frame(n=3, seq=np.array([5, 9, 100], np.int64))
    assert decode_frame(encode_frame(frame)).first_seq == 5


@pytest.mark.parametrize("first_seq", ["1", "00", " 0", None])
def test_first_seq_mismatch_is_bad_sequence(first_seq: str | None) -> None:
    err = _reject(_craft(meta={"first_seq": first_seq}), RejectReason.BAD_SEQUENCE, "first_seq")
    assert "seq[0] 0" in err.message


# -- encoder contract: refuse (with FrameError) what it cannot encode faithfully -------------


def test_encode_refuses_stacks_out_of_uint16_range() -> None:
    with pytest.raises(FrameError):
        encode_frame(make_frame(n=3, stacks=np.array([1, -1, 2], np.int64)))


def test_encode_refuses_columns_of_different_length_with_frame_error() -> None:
    with pytest.raises(FrameError):
        encode_frame(make_frame(n=4, x_m=np.zeros(3)))


# -- lying metadata: the reader trusts the lengths an IPC stream claims -----------------------


def test_batch_claiming_more_traces_than_its_body_holds_is_malformed() -> None:
    # the reader used to read the columns past the end of their buffers (found by fuzzing)
    layout = BatchLayout.of(encode_frame(make_frame(n=5, ns=16, time_zero_sample=0.0)))
    claims = {layout.length_at: 6} | {at: 6 for at in layout.node_at[:-1]}
    payload = layout.patched(claims | {layout.node_at[-1]: 6 * 16})
    _reject(payload, RejectReason.MALFORMED, "too small")


def test_buffer_shorter_than_its_column_is_malformed() -> None:
    # x_m claimed 5 values in a buffer of one; the decoder returned 4 values of other memory
    layout = BatchLayout.of(encode_frame(make_frame(n=5, ns=16, time_zero_sample=0.0)))
    x_data = 5  # buffers: validity, data of seq, t_s, x_m, ...
    assert layout.buffer(x_data)[1] == 5 * 8
    _reject(layout.patched({layout.buffer_at[x_data] + 8: 8}), RejectReason.MALFORMED, "column 2")


@pytest.mark.parametrize("child", [5 * 16 - 1, 5 * 16 + 1, 1, 10**12])
def test_samples_child_of_another_length_is_malformed(child: int) -> None:
    # a ValueError (cannot reshape) escaped decode_frame; the ingest filed it as key_mismatch
    layout = BatchLayout.of(encode_frame(make_frame(n=5, ns=16, time_zero_sample=0.0)))
    _reject(layout.patched({layout.node_at[-1]: child}), RejectReason.MALFORMED, "column 6")


def test_samples_child_longer_than_the_traces_is_read_to_n_times_ns() -> None:
    # Arrow allows a longer child; 9 int16 (18 bytes) leave room in the padding for one more
    frame = make_frame(n=1, ns=9, time_zero_sample=0.0, samples=np.arange(9, dtype=np.int16)[None])
    layout = BatchLayout.of(encode_frame(frame))
    samples_data = len(layout.buffer_at) - 1
    offset, size = layout.buffer(samples_data)
    assert size == 18 and offset + 24 <= len(layout.payload)
    payload = layout.patched({layout.node_at[-1]: 10, layout.buffer_at[samples_data] + 8: 20})
    _assert_bit_exact(decode_frame(payload), frame)


def test_null_count_without_a_bitmap_is_malformed() -> None:
    layout = BatchLayout.of(encode_frame(make_frame(n=5)))
    _reject(layout.patched({layout.node_at[3] + 8: 2}), RejectReason.MALFORMED, "column 3")


# -- compressed bodies: the size limit holds for what they decompress to ----------------------


def _compressed(frame: AscanFrame) -> bytes:
    batch = _batch(encode_frame(frame))
    return write_stream(
        {k: batch.column(k) for k in batch.schema.names}, batch.schema.metadata, compression="zstd"
    )


def test_compressed_frame_decodes() -> None:
    frame = make_frame(n=20, samples=np.zeros((20, 256), np.float32))
    payload = _compressed(frame)
    assert len(payload) < len(encode_frame(frame)) // 4
    _assert_bit_exact(decode_frame(payload), frame)


def test_compressed_frame_over_max_frame_bytes_decompressed_is_bad_size(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # a few kilobytes used to decompress to gigabytes before any size was checked
    frame = make_frame(n=20, samples=np.zeros((20, 256), np.float32))
    payload, decoded = _compressed(frame), len(encode_frame(frame))
    monkeypatch.setattr(frames, "MAX_FRAME_BYTES", decoded)
    assert decode_frame(payload).n_traces == 20
    monkeypatch.setattr(frames, "MAX_FRAME_BYTES", decoded // 2)
    assert len(payload) < decoded // 2
    _reject(payload, RejectReason.BAD_SIZE, "decompresses to")


def test_compressed_buffer_claiming_more_than_max_frame_bytes_is_bad_size() -> None:
    payload = _compressed(make_frame(n=20))
    layout = BatchLayout.of(payload)
    samples_at = layout.buffer(len(layout.buffer_at) - 1)[0]  # its int64 decompressed length
    assert layout._get(layout.body_at + samples_at) == 20 * 256 * 4
    _reject(layout.patched({layout.body_at + samples_at: 2**40}), RejectReason.BAD_SIZE, "1099")


def test_oversized_compressed_frame_is_refused_before_decompressing() -> None:
    payload = oversized_compressed_frame("s1", "c1")  # 20 KB, 268.6 MB decompressed
    assert len(payload) < 100_000
    started = time.perf_counter()
    _reject(payload, RejectReason.BAD_SIZE, "decompresses to")
    assert time.perf_counter() - started < 0.5  # decompressing would take seconds


# -- fuzz: every generated bad frame is refused with the reason it is tagged with ------------

FUZZ = Target("s1", "c1", unknown_surveys=("ghost",), huge=True)
_FUZZ_SETTINGS = settings(
    max_examples=300,
    derandomize=True,
    database=None,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


@_FUZZ_SETTINGS
@given(parts=frame_parts("s1", "c1"))
def test_generated_frames_are_valid_before_their_defect(parts) -> None:
    got = decode_frame(parts.payload())
    assert (got.survey, got.cart, got.n_traces, got.n_samples) == ("s1", "c1", parts.n, parts.ns)
    np.testing.assert_array_equal(got.samples, parts.samples)


@pytest.mark.parametrize("defect", DEFECTS)
@settings(_FUZZ_SETTINGS, max_examples=100)
@given(data=st.data())
def test_generated_bad_frames_are_refused_with_their_reason(defect: str, data) -> None:
    bad: BadFrame = data.draw(bad_frames(FUZZ, (defect,)))
    if bad.reason is RejectReason.KEY_MISMATCH:  # decodes; the ingest compares it with the key
        got = decode_frame(bad.payload)
        assert (got.survey, got.cart) != (bad.survey, bad.cart)
    elif bad.reason is RejectReason.UNKNOWN_SURVEY:  # decodes; the ingest looks the survey up
        got = decode_frame(bad.payload)
        assert (got.survey, got.cart) == (bad.survey, bad.cart)
        assert got.survey in FUZZ.unknown_surveys
    else:
        with pytest.raises(FrameError) as info:
            decode_frame(bad.payload)
        assert info.value.reason is bad.reason, info.value


def test_examples_are_the_same_on_every_run() -> None:
    first = examples(bad_frames(FUZZ), 200)
    assert [b.payload for b in examples(bad_frames(FUZZ), 200)] == [b.payload for b in first]
    assert len({b.defect for b in first}) > 10
