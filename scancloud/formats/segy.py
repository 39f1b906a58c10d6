"""SEG-Y recordings of GPR profiles, read with segyio (a dependency, imported when used).

The file is opened with ``ignore_geometry=True`` (a profile is a list of traces, not a cube),
big-endian first and little-endian when that fails (several GPR programs write little-endian
SEG-Y).
"""

from __future__ import annotations

from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from scancloud.formats.recording import (
    Recording,
    RecordingFormat,
    RecordingFormatError,
    antenna_freq,
    import_reader,
    make_recording,
)

"""How to install what this reader needs."""

PS_PER_NS = 1e3

FORMAT_BITS = {1: 32, 2: 32, 3: 16, 5: 32, 6: 64, 8: 8, 9: 64, 10: 32, 11: 16, 12: 64, 16: 8}
"""Bits per sample of each SEG-Y data sample format code (binary header bytes 3225-3226)."""

FEET_M = 0.3048
_MEASUREMENT_FEET = 2
_COORD_LENGTH_UNITS = (0, 1)


def read_segy(
    path: str | Path,
    *,
    dt_ns: float | None = None,
    trace_spacing_m: float | None = None,
    antenna_freq_hz: float | None = None,
) -> Recording:
    """Read a SEG-Y file of one GPR profile.

    Parameters
    ----------
    path : str or pathlib.Path
        The SEG-Y file.
    dt_ns : float or None
        Sample interval, ns, overriding the file's (see Notes).
    trace_spacing_m : float or None
        Trace spacing, m, for files without coordinates (SEG-Y has no field for it).
    antenna_freq_hz : float or None
        Antenna centre frequency, Hz (SEG-Y has no field for it: else the default).

    Returns
    -------
    Recording
        ``traces`` float32 (tracecount, samples) converted by segyio from the file's sample
        format; ``x_m``, ``y_m`` the source-receiver midpoints ``(Source + Group) / 2`` scaled by
        ``SourceGroupScalar`` (negative: divide) and converted from feet when the binary header's
        measurement system says feet, or None when every coordinate is 0 or they are
        geographic (``CoordinateUnits`` 2-4: kept raw in ``header``); ``antenna_offset_m`` the
        mean source-receiver distance (0 without coordinates); ``time_zero_sample = 0``
        (``DelayRecordingTime`` is kept in the header); ``range_ns = n_samples * dt_ns``.

    Raises
    ------
    ImportError
        When segyio is not installed.
    RecordingFormatError
        When segyio cannot open the file in either byte order, when it holds no traces, or
        when it has no sample interval and ``dt_ns`` is not given.

    Notes
    -----
    SEG-Y stores the sample interval as an integer number of microseconds (binary header
    bytes 3217-3218, else the first trace header's bytes 117-118). A GPR interval is a fraction
    of a nanosecond, so GPR programs write it in picoseconds into that field (their time axis
    scaled by 10**6, the usual GPR convention): this reader takes ``dt_ns = value / 1000``.
    Give ``dt_ns`` for a file written with another convention.
    """
    segyio = import_reader("segyio", "SEG-Y")
    path = Path(path)
    if not path.is_file():
        raise RecordingFormatError(f"{path}: cannot read the SEG-Y file: no such file")
    errors = []
    for endian in ("big", "little"):
        try:
            with segyio.open(str(path), "r", ignore_geometry=True, endian=endian) as f:
                code = int(f.bin[segyio.BinField.Format])
                if code not in FORMAT_BITS or f.tracecount < 1 or len(f.samples) < 1:
                    errors.append(f"{endian}-endian: format code {code}, {f.tracecount} traces")
                    continue
                return _read_open(f, segyio, path, endian, dt_ns, trace_spacing_m, antenna_freq_hz)
        except (RuntimeError, OSError, ValueError, IndexError) as exc:
            if isinstance(exc, RecordingFormatError):
                raise
            errors.append(f"{endian}-endian: {exc}")
    raise RecordingFormatError(f"{path}: not a readable SEG-Y file ({'; '.join(errors)})")


def _read_open(
    f: Any,
    segyio: ModuleType,
    path: Path,
    endian: str,
    dt_ns: float | None,
    trace_spacing_m: float | None,
    antenna_freq_hz: float | None,
) -> Recording:
    """The recording of an open segyio file."""
    field = segyio.TraceField
    binary = f.bin
    interval = int(binary[segyio.BinField.Interval])
    if interval <= 0:
        interval = int(f.header[0][field.TRACE_SAMPLE_INTERVAL])
    if dt_ns is None:
        if interval <= 0:
            raise RecordingFormatError(f"{path}: no sample interval in the file: give dt_ns")
        dt_ns = interval / PS_PER_NS
    traces = np.asarray(f.trace.raw[:], dtype=np.float32)
    traces = traces.reshape(f.tracecount, -1)

    def column(key: int) -> np.ndarray:
        return np.asarray(f.attributes(key)[:], dtype=np.float64)

    scalar = column(field.SourceGroupScalar)
    scale = np.ones_like(scalar)
    scale[scalar > 0] = scalar[scalar > 0]
    scale[scalar < 0] = -1.0 / scalar[scalar < 0]
    if int(binary[segyio.BinField.MeasurementSystem]) == _MEASUREMENT_FEET:
        scale = scale * FEET_M
    src = np.stack([column(field.SourceX), column(field.SourceY)]) * scale
    grp = np.stack([column(field.GroupX), column(field.GroupY)]) * scale
    units = int(column(field.CoordinateUnits)[0])
    header: dict[str, object] = {
        "file": str(path),
        "endian": endian,
        "format_code": int(binary[segyio.BinField.Format]),
        "interval_field": interval,
        "measurement_system": int(binary[segyio.BinField.MeasurementSystem]),
        "coordinate_units": units,
        "delay_recording_time": int(f.header[0][field.DelayRecordingTime]),
        "first_source_xy": [float(v) for v in src[:, 0]],
        "first_group_xy": [float(v) for v in grp[:, 0]],
    }
    has_xy = bool(np.any(src) or np.any(grp)) and units in _COORD_LENGTH_UNITS
    mid = (src + grp) / 2.0
    offset = float(np.mean(np.hypot(*(grp - src)))) if has_xy else 0.0
    n_samples = traces.shape[1]
    return make_recording(
        path,
        traces=traces,
        dt_ns=float(dt_ns),
        time_zero_sample=0.0,
        antenna_freq_hz=antenna_freq(None, antenna_freq_hz, header),
        antenna_offset_m=offset,
        trace_spacing_m=trace_spacing_m,
        x_m=np.ascontiguousarray(mid[0]) if has_xy else None,
        y_m=np.ascontiguousarray(mid[1]) if has_xy else None,
        bits=FORMAT_BITS[int(binary[segyio.BinField.Format])],
        range_ns=n_samples * float(dt_ns),
        format=RecordingFormat.SEGY,
        header=header,
    )
