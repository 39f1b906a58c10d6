"""Sensors & Software pulseEKKO / Noggin ``.DT1`` recordings with their ``.HD`` header.

``.HD`` is text: a few free lines (a ``1234`` line, the instrument, a date), then one
``KEY = value`` per line, read by key (:data:`HD_KEYS`). ``.DT1`` is fixed-size records,
little-endian: per trace a 128-byte header (:data:`TRACE_HEADER_DTYPE`: 25 four-byte words
of which three pairs are float64 GPS coordinates, then a 28-byte comment) followed by the
samples, int16 (``bytes/point = 2``; 4 is read as int32).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from scancloud.formats.recording import (
    Recording,
    RecordingFormat,
    RecordingFormatError,
    antenna_freq,
    companion,
    header_number,
    make_recording,
    parse_text_header,
    read_bytes,
)

TRACE_HEADER_BYTES = 128
"""Size of the header before each trace's samples, bytes."""

TRACE_HEADER_DTYPE = np.dtype(
    [
        ("trace_number", "<f4"),
        ("position", "<f4"),
        ("n_points", "<f4"),
        ("topography", "<f4"),
        ("unused_a", "<f4"),
        ("bytes_per_point", "<f4"),
        ("time_window_ns", "<f4"),
        ("n_stacks", "<f4"),
        ("gps_x", "<f8"),
        ("gps_y", "<f8"),
        ("gps_z", "<f8"),
        ("rx_x", "<f4"),
        ("rx_y", "<f4"),
        ("rx_z", "<f4"),
        ("tx_x", "<f4"),
        ("tx_y", "<f4"),
        ("tx_z", "<f4"),
        ("time_zero_adjustment", "<f4"),
        ("zero_flag", "<f4"),
        ("n_channels", "<f4"),
        ("time_of_day_s", "<f4"),
        ("comment_flag", "<f4"),
        ("comment", "S28"),
    ]
)
"""The 128-byte trace header of a ``.DT1`` record (position in ``POSITION UNITS``)."""

HD_KEYS = (
    "NUMBER OF TRACES",
    "NUMBER OF PTS/TRC",
    "TIMEZERO AT POINT",
    "TOTAL TIME WINDOW",
    "STARTING POSITION",
    "FINAL POSITION",
    "STEP SIZE USED",
    "POSITION UNITS",
    "NOMINAL FREQUENCY",
    "ANTENNA SEPARATION",
)
"""The ``.HD`` keys the reader uses (all others are kept in the header too)."""

UNIT_TO_M = {
    "m": 1.0, "metre": 1.0, "metres": 1.0, "meter": 1.0, "meters": 1.0, "cm": 0.01,
    "mm": 0.001, "ft": 0.3048, "feet": 0.3048, "foot": 0.3048, "in": 0.0254, "inch": 0.0254,
    "inches": 0.0254,
}  # fmt: skip
"""Metres per ``POSITION UNITS`` value (lower-case)."""

SAMPLE_DTYPES = {2: np.dtype("<i2"), 4: np.dtype("<i4")}
"""Sample type by the ``bytes/point`` of the trace headers."""


def read_dt1(path: str | Path, *, antenna_freq_hz: float | None = None) -> Recording:
    """Read a pulseEKKO ``.DT1`` file and the ``.HD`` beside it.

    Parameters
    ----------
    path : str or pathlib.Path
        The ``.DT1`` file (or its ``.HD``: the ``.DT1`` beside it is read).
    antenna_freq_hz : float or None
        Antenna centre frequency, Hz, overriding ``NOMINAL FREQUENCY`` (MHz).

    Returns
    -------
    Recording
        ``traces`` float32 (NUMBER OF TRACES, NUMBER OF PTS/TRC), the integer samples as they
        are. ``dt_ns = TOTAL TIME WINDOW / NUMBER OF PTS/TRC`` (as RGPR and ImpDAR);
        ``time_zero_sample = TIMEZERO AT POINT - 1`` (pulseEKKO counts points from 1);
        ``x_m`` the trace-header positions converted from ``POSITION UNITS`` to metres and
        ``y_m = 0`` (positions along the line); ``trace_spacing_m`` from ``STEP SIZE USED``;
        ``antenna_offset_m`` from ``ANTENNA SEPARATION`` (same units). ``header`` holds every
        ``.HD`` value (strings) and the trace-header time-zero adjustments and stacks.

    Raises
    ------
    RecordingFormatError
        When the ``.HD`` is missing or lacks NUMBER OF TRACES / NUMBER OF PTS/TRC / TOTAL TIME
        WINDOW, when the ``.DT1`` is not ``NUMBER OF TRACES`` whole records (truncated or
        not DT1), when a trace header disagrees with the ``.HD`` on the number of points, or
        when the position unit is unknown.
    """
    path = Path(path)
    if path.suffix.lower() == ".hd":
        path = companion(path, (".dt1",), "data file")
    hd_path = companion(path, (".hd",), ".HD header")
    hd = parse_text_header(read_bytes(hd_path, ".HD header").decode("latin-1"), "=")
    n_traces = _count(hd, "NUMBER OF TRACES", hd_path)
    n_points = _count(hd, "NUMBER OF PTS/TRC", hd_path)
    window_ns = header_number(hd, "TOTAL TIME WINDOW", hd_path)
    unit = hd.get("POSITION UNITS", "m").strip().lower() or "m"
    if unit not in UNIT_TO_M:
        raise RecordingFormatError(
            f"{hd_path}: POSITION UNITS = {unit!r} is not one of {', '.join(UNIT_TO_M)}"
        )
    to_m = UNIT_TO_M[unit]

    data = read_bytes(path, "DT1 file")
    if len(data) < TRACE_HEADER_BYTES:
        raise RecordingFormatError(f"{path}: {len(data)} bytes, shorter than one trace header")
    bpp = float(np.frombuffer(data, TRACE_HEADER_DTYPE, count=1)[0]["bytes_per_point"])
    if bpp not in SAMPLE_DTYPES:
        raise RecordingFormatError(
            f"{path}: the first trace header says {bpp} bytes per point (2 or 4): not a DT1 file"
        )
    sample_dtype = SAMPLE_DTYPES[int(bpp)]
    record = np.dtype([("h", TRACE_HEADER_DTYPE), ("samples", sample_dtype, (n_points,))])
    expected = n_traces * record.itemsize
    if len(data) != expected:
        what = "truncated" if len(data) < expected else "longer than its .HD says"
        raise RecordingFormatError(
            f"{path}: {what}: {len(data)} bytes, the .HD declares {n_traces} traces of "
            f"{n_points} points ({expected} bytes)"
        )
    records = np.frombuffer(data, record)
    heads = records["h"]
    bad = np.flatnonzero((heads["n_points"] != n_points) | (heads["bytes_per_point"] != bpp))
    if bad.size:
        k = int(bad[0])
        raise RecordingFormatError(
            f"{path}: trace {k} header says {heads['n_points'][k]} points of "
            f"{heads['bytes_per_point'][k]} bytes, the .HD {n_points} of {bpp:g}: not this DT1's "
            "layout"
        )

    header: dict[str, object] = {"file": str(path), "hd_file": str(hd_path), **hd}
    adjustments = np.unique(heads["time_zero_adjustment"])
    header["trace_time_zero_adjustment"] = [float(v) for v in adjustments]
    header["trace_stacks"] = [int(v) for v in np.unique(heads["n_stacks"])]
    freq_mhz = header_number(hd, "NOMINAL FREQUENCY", hd_path, default=math.nan)
    step = header_number(hd, "STEP SIZE USED", hd_path, default=0.0) * to_m
    x_m = heads["position"].astype(np.float64) * to_m
    return make_recording(
        path,
        traces=records["samples"].astype(np.float32),
        dt_ns=window_ns / n_points,
        time_zero_sample=header_number(hd, "TIMEZERO AT POINT", hd_path, default=1.0) - 1.0,
        antenna_freq_hz=antenna_freq(freq_mhz * 1e6, antenna_freq_hz, header),
        antenna_offset_m=abs(header_number(hd, "ANTENNA SEPARATION", hd_path, default=0.0)) * to_m,
        trace_spacing_m=abs(step) if step else None,
        x_m=x_m,
        y_m=np.zeros_like(x_m),
        bits=8 * sample_dtype.itemsize,
        range_ns=window_ns,
        format=RecordingFormat.DT1,
        header=header,
    )


def _count(hd: dict[str, str], key: str, hd_path: Path) -> int:
    """A positive whole number of the ``.HD``."""
    value = header_number(hd, key, hd_path)
    if not (value >= 1 and value == int(value)):
        raise RecordingFormatError(f"{hd_path}: {key} = {hd[key]!r} is not a positive count")
    return int(value)
