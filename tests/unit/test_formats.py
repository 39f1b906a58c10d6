"""Tests of scancloud.formats: readers of DZT, DT1/HD, RD3/RAD, SEG-Y and gprMax recordings.

The GSSI reader is checked on a real SIR 3000 file (GPRPy's example data) against the header
values verified with readgssi and against readgssi's samples; DT1 and RD3 on files written
byte for byte by :mod:`scancloud.formats.writers`; SEG-Y on files written by segyio; the gprMax
reader on a real (tiny) gprMax run.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from scancloud.formats import (
    DEFAULT_ANTENNA_FREQ_HZ,
    Recording,
    RecordingFormat,
    RecordingFormatError,
    format_of,
    read_dt1,
    read_dzt,
    read_rd3,
    read_recording,
)
from scancloud.formats.writers import write_dt1, write_dzt, write_rd3

DATA = Path(__file__).resolve().parents[1] / "data" / "gssi"
DZT_FILE = DATA / "FILE____032.DZT"

# The header of FILE____032.DZT as readgssi 0.0.22 reads it (dzt.readdzt, verified by hand).
DZT_SAMPLES = 512
DZT_BITS = 16
DZT_RANGE_NS = 48.0
DZT_TRACES = 1040
DZT_SPM = 50.0
DZT_SPS = 100.0
DZT_MARKS = list(range(0, 1001, 100))


def _ints(rng: np.random.Generator, shape: tuple[int, ...], lo: int, hi: int, dtype: str):
    return rng.integers(lo, hi, shape, endpoint=True).astype(dtype)


# ---------------------------------------------------------------------------------- GSSI DZT


def test_dzt_real_file_header_values_and_size() -> None:
    rec = read_recording(DZT_FILE)
    h = rec.header
    assert rec.format is RecordingFormat.DZT
    assert (h["rh_nsamp"], h["rh_bits"], h["rhf_range"], h["n_scans"]) == (
        DZT_SAMPLES,
        DZT_BITS,
        DZT_RANGE_NS,
        DZT_TRACES,
    )
    assert (h["rhf_spm"], h["rhf_sps"], h["rhf_mpm"]) == (DZT_SPM, DZT_SPS, 0.5)
    assert h["rhf_position"] == 0.0
    assert (h["rh_nchan"], h["rh_data"], h["rh_zero"], h["rhf_epsr"]) == (1, 1024, 0, 6.0)
    assert (h["antenna"], h["system"], h["system_name"]) == ("400MHz", 3, "SIR 3000")
    assert (h["rhb_cdt"], h["rhb_mdt"]) == ("2017-03-21T00:36:46", "2017-03-21T00:38:06")
    assert h["marks"] == DZT_MARKS
    assert rec.traces.shape == (DZT_TRACES, DZT_SAMPLES) and rec.traces.dtype == np.float32
    assert rec.bits == DZT_BITS and rec.range_ns == DZT_RANGE_NS
    assert rec.dt_ns == DZT_RANGE_NS / DZT_SAMPLES
    assert rec.trace_spacing_m == pytest.approx(1.0 / DZT_SPM)
    assert rec.antenna_freq_hz == 400e6 and h["antenna_freq_from"] == "file"
    assert rec.x_m is None and rec.y_m is None and rec.time_zero_sample == 0.0
    assert DZT_FILE.stat().st_size == 1024 + DZT_TRACES * DZT_SAMPLES * DZT_BITS // 8
    # zero-centred: the 16-bit offset is removed, samples 0 and 1 (scan number, mark) blanked
    assert abs(float(np.median(rec.traces[:, 2:]))) < 200.0
    assert not rec.traces[:, :2].any()


def test_dzt_real_file_matches_readgssi(capsys: pytest.CaptureFixture[str]) -> None:
    dzt = pytest.importorskip("readgssi.dzt")
    header, arrays, _ = dzt.readdzt(str(DZT_FILE))
    capsys.readouterr()  # readgssi prints its warnings
    theirs = np.asarray(arrays[0]).T  # (traces, samples) of raw unsigned words
    raw = read_dzt(DZT_FILE, blank_samples=0)
    ours = raw.header
    for key in ("rh_nsamp", "rh_bits", "rhf_range", "rhf_spm", "rhf_sps", "rhf_mpm"):
        assert ours[key] == header[key], key
    for key in ("rhf_position", "rh_nchan", "rhf_epsr", "rh_zero", "rh_data", "rh_npass"):
        assert ours[key] == header[key], key
    assert ours["data_offset"] == header["data_offset"]
    assert ours["antenna"] == header["rh_antname"][0]
    assert raw.antenna_freq_hz == header["antfreq"][0] * 1e6
    assert ours["marks"] == header["marks"]
    assert ours["rhb_cdt"] == header["rhb_cdt"].replace(tzinfo=None).isoformat()
    assert theirs.shape == (DZT_TRACES, DZT_SAMPLES)
    np.testing.assert_array_equal(raw.traces, theirs.astype(np.float32) - 32768.0)
    blanked = read_dzt(DZT_FILE)
    np.testing.assert_array_equal(blanked.traces[:, 2:], raw.traces[:, 2:])


@pytest.mark.parametrize(
    ("bits", "dtype", "zero"), [(8, "u1", 128), (16, "u2", 32768), (32, "i4", 0)]
)
def test_dzt_written_bits_and_channels(tmp_path: Path, bits: int, dtype: str, zero: int) -> None:
    rng = np.random.default_rng(bits)
    info = np.iinfo(dtype)
    raw = _ints(rng, (5, 2, 9), int(info.min), int(info.max) // 2, dtype)  # 5 scans, 2 channels
    path = write_dzt(
        tmp_path / "LINE.DZT", raw, range_ns=18.0, bits=bits, spm=25.0, antenna="5103", zero=3
    )
    assert path.stat().st_size == 2 * 1024 + raw.nbytes
    for channel in (0, 1):
        rec = read_dzt(path, channel=channel, blank_samples=0)
        np.testing.assert_array_equal(rec.traces, raw[:, channel].astype(np.float32) - zero)
        assert rec.bits == bits and rec.dt_ns == 2.0 and rec.trace_spacing_m == 0.04
        assert rec.antenna_freq_hz == 400e6  # model code 5103 in the table
        assert rec.time_zero_sample == 3.0 and rec.header["rh_nchan"] == 2
    assert not read_dzt(path, channel=1).traces[:, :2].any()
    with pytest.raises(RecordingFormatError, match="channel 2 asked, the file has 2"):
        read_dzt(path, channel=2)


def test_dzt_antenna_frequency_from_name_caller_or_default(tmp_path: Path) -> None:
    raw = np.full((2, 4), 32768, dtype=np.uint16)
    named = write_dzt(tmp_path / "A.DZT", raw, range_ns=4.0, antenna="1.5GHz")
    assert read_dzt(named).antenna_freq_hz == 1.5e9
    unknown = write_dzt(tmp_path / "B.DZT", raw, range_ns=4.0, antenna="MYSTERY")
    rec = read_dzt(unknown)
    assert rec.antenna_freq_hz == DEFAULT_ANTENNA_FREQ_HZ
    assert rec.header["antenna_freq_from"] == "default"
    assert read_dzt(unknown, antenna_freq_hz=270e6).header["antenna_freq_from"] == "caller"
    assert rec.trace_spacing_m is None  # spm = 0: no distance encoder
    assert not rec.traces.any()  # 32768 is zero


def test_dzt_truncated_or_not_dzt(tmp_path: Path) -> None:
    cut = tmp_path / "CUT.DZT"
    cut.write_bytes(DZT_FILE.read_bytes()[:-100])
    with pytest.raises(RecordingFormatError, match=r"CUT\.DZT: truncated"):
        read_recording(cut)
    short = tmp_path / "SHORT.DZT"
    short.write_bytes(DZT_FILE.read_bytes()[:600])
    with pytest.raises(RecordingFormatError, match="shorter than the 1024-byte DZT header"):
        read_recording(short)
    text = tmp_path / "NOTES.DZT"
    text.write_bytes(b"not a radar file\n" * 100)
    with pytest.raises(RecordingFormatError, match=r"NOTES\.DZT: rh_bits = .* not a DZT file"):
        read_recording(text)
    header_only = tmp_path / "EMPTY.DZT"
    header_only.write_bytes(DZT_FILE.read_bytes()[:1024])
    with pytest.raises(RecordingFormatError, match="truncated: 0 bytes"):
        read_recording(header_only)


# ------------------------------------------------------------------------- pulseEKKO DT1/HD


def test_dt1_round_trip(tmp_path: Path) -> None:
    rng = np.random.default_rng(7)
    samples = _ints(rng, (6, 11), -32768, 32767, "i2")
    positions = 2.0 + 0.25 * np.arange(6)
    dt1, hd = write_dt1(
        tmp_path / "LINE01.DT1",
        samples,
        positions=positions,
        time_window_ns=22.0,
        timezero_point=4.0,
        step=0.25,
        freq_mhz=100.0,
        antenna_separation=1.0,
    )
    assert dt1.stat().st_size == 6 * (128 + 2 * 11)
    rec = read_recording(dt1)
    assert rec.format is RecordingFormat.DT1
    np.testing.assert_array_equal(rec.traces, samples.astype(np.float32))
    np.testing.assert_array_equal(rec.x_m, positions)  # exact in float32
    np.testing.assert_array_equal(rec.y_m, np.zeros(6))
    assert (rec.dt_ns, rec.range_ns, rec.time_zero_sample) == (2.0, 22.0, 3.0)
    assert (rec.trace_spacing_m, rec.antenna_offset_m, rec.antenna_freq_hz) == (0.25, 1.0, 100e6)
    assert rec.bits == 16
    h = rec.header
    assert (h["NUMBER OF TRACES"], h["NUMBER OF PTS/TRC"], h["POSITION UNITS"]) == ("6", "11", "m")
    assert h["NUMBER OF STACKS"] == "4" and h["trace_stacks"] == [4] and h["hd_file"] == str(hd)
    # the .HD names the same recording
    np.testing.assert_array_equal(read_recording(hd).traces, rec.traces)


def test_dt1_feet_and_32_bit(tmp_path: Path) -> None:
    samples = np.arange(12, dtype=np.int32).reshape(3, 4) * 100_000
    dt1, _ = write_dt1(
        tmp_path / "FT.DT1",
        samples,
        positions=[0.0, 1.0, 2.0],
        time_window_ns=8.0,
        step=1.0,
        position_units="ft",
        antenna_separation=2.0,
        freq_mhz=None,
        bytes_per_point=4,
    )
    rec = read_dt1(dt1)
    np.testing.assert_array_equal(rec.traces, samples.astype(np.float32))
    np.testing.assert_allclose(rec.x_m, [0.0, 0.3048, 0.6096])
    assert rec.trace_spacing_m == pytest.approx(0.3048)
    assert rec.antenna_offset_m == pytest.approx(0.6096)
    assert rec.bits == 32 and rec.antenna_freq_hz == DEFAULT_ANTENNA_FREQ_HZ


def test_dt1_missing_hd_truncated_or_inconsistent(tmp_path: Path) -> None:
    samples = np.zeros((3, 5), dtype=np.int16)
    dt1, hd = write_dt1(tmp_path / "L.DT1", samples, positions=[0.0, 0.1, 0.2], time_window_ns=5.0)
    data = dt1.read_bytes()
    dt1.write_bytes(data[:-3])
    with pytest.raises(RecordingFormatError, match=r"L\.DT1: truncated: .* declares 3 traces"):
        read_recording(dt1)
    dt1.write_bytes(data)
    hd.write_text(hd.read_text().replace("PTS/TRC  = 5", "PTS/TRC  = 4"))
    with pytest.raises(RecordingFormatError, match=r"longer than its \.HD says"):
        read_recording(dt1)
    hd.write_text(hd.read_text().replace("TOTAL TIME WINDOW", "WINDOW"))
    with pytest.raises(RecordingFormatError, match="has no TOTAL TIME WINDOW"):
        read_recording(dt1)
    hd.unlink()
    with pytest.raises(RecordingFormatError, match=r"L\.DT1: its \.HD header L\.HD is not beside"):
        read_recording(dt1)
    other = tmp_path / "M.DT1"
    write_dt1(other, np.zeros((3, 4), dtype=np.int16), positions=[0, 1, 2], time_window_ns=4.0)
    other.write_bytes(data[: 3 * (128 + 8)])  # DT1 records of 5 points cut to the size of 4
    with pytest.raises(RecordingFormatError, match=r"trace 0 header says 5\.0 points"):
        read_recording(other)


# ------------------------------------------------------------------------------- MALA RD3/RAD


@pytest.mark.parametrize(("suffix", "dtype", "bits"), [(".rd3", "i2", 16), (".RD7", "i4", 32)])
def test_rd3_round_trip(tmp_path: Path, suffix: str, dtype: str, bits: int) -> None:
    rng = np.random.default_rng(bits)
    info = np.iinfo(dtype)
    samples = _ints(rng, (7, 16), int(info.min), int(info.max), dtype)
    data, rad = write_rd3(
        tmp_path / f"DAT_0001{suffix}",
        samples,
        sampling_freq_mhz=4000.0,
        distance_interval_m=0.05,
        antennas="MALA 800 MHz shielded",
        antenna_separation_m=0.14,
    )
    assert data.stat().st_size == samples.nbytes
    for path in (data, rad):
        rec = read_recording(path)
        assert rec.format is RecordingFormat.RD3 and rec.bits == bits
        np.testing.assert_array_equal(rec.traces, samples.astype(np.float32))  # int32: rounded
        assert (rec.dt_ns, rec.range_ns, rec.trace_spacing_m) == (0.25, 4.0, 0.05)
        assert (rec.antenna_freq_hz, rec.antenna_offset_m) == (800e6, 0.14)
        assert rec.x_m is None and rec.header["LAST TRACE"] == "7"


def test_rd3_missing_rad_truncated_or_wrong_count(tmp_path: Path) -> None:
    samples = np.ones((4, 8), dtype=np.int16)
    data, rad = write_rd3(tmp_path / "P.rd3", samples, sampling_freq_mhz=1000.0, last_trace=5)
    with pytest.raises(RecordingFormatError, match=r"P\.rd3: holds 4 traces, .* LAST TRACE = 5"):
        read_rd3(data)
    write_rd3(data, samples, sampling_freq_mhz=1000.0)
    rec = read_rd3(data)
    assert rec.trace_spacing_m is None and rec.antenna_freq_hz == 500e6  # "500 MHz shielded"
    data.write_bytes(data.read_bytes()[:-1])
    with pytest.raises(RecordingFormatError, match=r"P\.rd3: truncated"):
        read_rd3(data)
    rad.unlink()
    with pytest.raises(RecordingFormatError, match=r"its .RAD header P\.RAD is not beside it"):
        read_recording(data)


# ------------------------------------------------------------------------------------- SEG-Y


def _write_segy(
    path: Path, traces: np.ndarray, *, endian: str, interval: int, coords: bool
) -> None:
    segyio = pytest.importorskip("segyio")
    spec = segyio.spec()
    spec.format = 5
    spec.samples = list(range(traces.shape[1]))
    spec.tracecount = traces.shape[0]
    spec.endian = endian
    field = segyio.TraceField
    with segyio.create(str(path), spec) as f:
        f.bin.update({segyio.BinField.Interval: interval, segyio.BinField.Format: 5})
        for i, trace in enumerate(traces):
            f.header[i] = {
                field.SourceX: 1000 + 50 * i if coords else 0,
                field.GroupX: 1200 + 50 * i if coords else 0,
                field.SourceY: 300 if coords else 0,
                field.GroupY: 300 if coords else 0,
                field.SourceGroupScalar: -100,
                field.TRACE_SAMPLE_COUNT: traces.shape[1],
            }
            f.trace[i] = trace


@pytest.mark.parametrize("endian", ["big", "little"])
def test_segy_written_by_segyio(tmp_path: Path, endian: str) -> None:
    traces = np.random.default_rng(3).normal(size=(5, 12)).astype(np.float32)
    path = tmp_path / "profile.sgy"
    _write_segy(path, traces, endian=endian, interval=100, coords=True)
    rec = read_recording(path)
    assert rec.format is RecordingFormat.SEGY and rec.header["endian"] == endian
    np.testing.assert_array_equal(rec.traces, traces)
    assert rec.dt_ns == pytest.approx(0.1) and rec.range_ns == pytest.approx(1.2)  # 100 ps
    np.testing.assert_allclose(rec.x_m, 11.0 + 0.5 * np.arange(5))  # (10 + 12) / 2 m, -100: /100
    np.testing.assert_allclose(rec.y_m, np.full(5, 3.0))
    assert rec.antenna_offset_m == pytest.approx(2.0) and rec.bits == 32


def test_segy_without_coordinates_and_dt_override(tmp_path: Path) -> None:
    path = tmp_path / "plain.segy"
    _write_segy(path, np.zeros((3, 4), dtype=np.float32), endian="big", interval=50, coords=False)
    rec = read_recording(path, dt_ns=0.2, trace_spacing_m=0.02)
    assert rec.x_m is None and rec.y_m is None and rec.antenna_offset_m == 0.0
    assert (rec.dt_ns, rec.trace_spacing_m, rec.header["interval_field"]) == (0.2, 0.02, 50)
    junk = tmp_path / "junk.sgy"
    junk.write_bytes(b"GPR" * 2000)
    with pytest.raises(RecordingFormatError, match=r"junk\.sgy: not a readable SEG-Y file"):
        read_recording(junk)


# ------------------------------------------------------------------------------------ gprMax

SCENE = """#title: tiny B-scan for the reader tests
#domain: 0.060 0.060 0.002
#dx_dy_dz: 0.002 0.002 0.002
#time_window: 1e-9
#material: 4 0 1 0 soil
#waveform: ricker 1 2e9 pulse
#hertzian_dipole: z 0.010 0.050 0 pulse
#rx: 0.020 0.050 0
#src_steps: 0.004 0 0
#rx_steps: 0.004 0 0
#box: 0 0 0 0.060 0.040 0.002 soil
"""


@pytest.fixture(scope="module")
def gprmax_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real 3-trace gprMax B-scan and its merged file (about 3 s)."""
    if importlib.util.find_spec("gprMax") is None:
        pytest.skip("gprMax is not installed")
    pytest.importorskip("h5py")
    folder = tmp_path_factory.mktemp("gprmax")
    (folder / "scene.in").write_text(SCENE)
    cmds = [
        [sys.executable, "-m", "gprMax", "scene.in", "-n", "3", "--hide-progress-bars"],
        [sys.executable, "-m", "gprMax.toolboxes.Utilities.outputfiles_merge", "scene"],
    ]
    env = os.environ | {"OMP_NUM_THREADS": "1"}
    for cmd in cmds:
        done = subprocess.run(cmd, cwd=folder, env=env, capture_output=True, text=True, check=False)
        assert done.returncode == 0, done.stdout + done.stderr
    return folder


def test_gprmax_merged_bscan(gprmax_run: Path) -> None:
    h5py = pytest.importorskip("h5py")
    merged = gprmax_run / "scene_merged.h5"
    rec = read_recording(merged)
    with h5py.File(merged, "r") as f:
        expected = np.asarray(f["rxs/rx1/Ez"]).T
        dt_s = float(f.attrs["dt"])
        iterations = int(f.attrs["Iterations"])
    assert rec.format is RecordingFormat.GPRMAX
    assert rec.traces.shape == (3, iterations)
    np.testing.assert_array_equal(rec.traces, expected)
    assert rec.dt_ns == pytest.approx(dt_s * 1e9, rel=1e-12)
    assert rec.range_ns == pytest.approx(iterations * dt_s * 1e9)
    np.testing.assert_allclose(rec.x_m, [0.015, 0.019, 0.023])  # (Tx + Rx) / 2, steps 4 mm
    np.testing.assert_allclose(rec.y_m, 0.0, atol=1e-12)
    assert rec.trace_spacing_m == pytest.approx(0.004)
    assert rec.antenna_offset_m == pytest.approx(0.01)
    assert rec.antenna_freq_hz == 2e9  # from the waveform of the first run, beside the file
    assert rec.time_zero_sample == 0.0 and rec.bits == 32
    assert np.abs(rec.traces).max() > 0


def test_gprmax_single_run_and_components(gprmax_run: Path) -> None:
    h5py = pytest.importorskip("h5py")
    run = gprmax_run / "scene2.h5"
    rec = read_recording(run, component="Hx")
    with h5py.File(run, "r") as f:
        np.testing.assert_array_equal(rec.traces[0], np.asarray(f["rxs/rx1/Hx"]))
    assert rec.traces.shape[0] == 1 and rec.time_zero_sample == 0.5  # H half a step earlier
    np.testing.assert_allclose(rec.x_m, [0.019])
    with pytest.raises(RecordingFormatError, match="rxs/rx2"):
        read_recording(run, rx=2)
    with pytest.raises(RecordingFormatError, match="component 'Vz'"):
        read_recording(run, component="Vz")


# ------------------------------------------------------------------- dispatch and the record


def test_read_recording_dispatch_and_wrong_formats(tmp_path: Path) -> None:
    assert format_of("a.DZT") is RecordingFormat.DZT and format_of("b.Hd") is RecordingFormat.DT1
    assert format_of("x_merged.out") is RecordingFormat.GPRMAX
    copy = tmp_path / "scan.bin"
    shutil.copyfile(DZT_FILE, copy)
    with pytest.raises(RecordingFormatError, match=r"scan\.bin: unknown extension '\.bin'"):
        read_recording(copy)
    with pytest.raises(RecordingFormatError, match="unknown format 'gssi'"):
        read_recording(copy, fmt="gssi")
    assert read_recording(copy, fmt="DZT").traces.shape == (DZT_TRACES, DZT_SAMPLES)
    with pytest.raises(RecordingFormatError, match=r"its .HD header scan\.HD is not beside it"):
        read_recording(copy, fmt=RecordingFormat.DT1)
    if importlib.util.find_spec("h5py") is not None:
        with pytest.raises(RecordingFormatError, match="not an HDF5 file"):
            read_recording(copy, fmt="gprmax")
    with pytest.raises(RecordingFormatError, match=r"nothing\.dzt: cannot read the DZT file"):
        read_recording(tmp_path / "nothing.dzt")


def _fields(**changes: object) -> dict[str, object]:
    base: dict[str, object] = {
        "traces": np.zeros((3, 4), dtype=np.float32),
        "dt_ns": 0.1,
        "time_zero_sample": 0.0,
        "antenna_freq_hz": 500e6,
        "antenna_offset_m": 0.1,
        "trace_spacing_m": None,
        "x_m": None,
        "y_m": None,
        "bits": 16,
        "range_ns": 0.4,
        "format": RecordingFormat.DZT,
    }
    return base | changes


@pytest.mark.parametrize(
    ("changes", "says"),
    [
        ({"traces": np.zeros((3, 4))}, "float32"),
        ({"traces": np.zeros(4, dtype=np.float32)}, "float32"),
        ({"traces": np.full((1, 2), np.nan, dtype=np.float32)}, "NaN"),
        ({"dt_ns": 0.0}, "dt_ns"),
        ({"dt_ns": float("inf")}, "dt_ns"),
        ({"x_m": np.zeros(3)}, "both"),
        ({"x_m": np.zeros(2), "y_m": np.zeros(2)}, r"shape \(3,\)"),
        ({"trace_spacing_m": -1.0}, "trace_spacing_m"),
        ({"bits": 12}, "bits"),
        ({"format": "dzt"}, "RecordingFormat"),
    ],
)
def test_recording_validates(changes: dict[str, object], says: str) -> None:
    with pytest.raises(ValueError, match=says):
        Recording(**_fields(**changes))  # type: ignore[arg-type]
    assert Recording(**_fields()).n_traces == 3  # type: ignore[arg-type]


def test_package_imports_numpy_only() -> None:
    code = (
        "import sys, scancloud.formats; "
        "print(sorted(m for m in ('h5py', 'segyio', 'readgssi', 'zenoh') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
