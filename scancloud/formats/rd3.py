"""MALA ``.RD3`` / ``.RD7`` recordings with their ``.RAD`` header.

``.RAD`` is text, one ``KEY:value`` per line (:data:`RAD_KEYS`). The data file holds the traces
one after the other, ``SAMPLES`` little-endian samples each, with no trace header: int16 in
``.RD3``, int32 in ``.RD7``.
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
    freq_from_text,
    header_number,
    make_recording,
    parse_text_header,
    read_bytes,
)

RAD_KEYS = (
    "SAMPLES",
    "FREQUENCY",
    "TIMEWINDOW",
    "LAST TRACE",
    "DISTANCE FLAG",
    "DISTANCE INTERVAL",
    "ANTENNAS",
    "ANTENNA SEPARATION",
)
"""The ``.RAD`` keys the reader uses (all others are kept in the header too)."""

SAMPLE_DTYPES = {".rd3": np.dtype("<i2"), ".rd7": np.dtype("<i4")}
"""Sample type by data-file suffix (lower-case)."""


def read_rd3(path: str | Path, *, antenna_freq_hz: float | None = None) -> Recording:
    """Read a MALA ``.RD3`` (or ``.RD7``) file and the ``.RAD`` beside it.

    Parameters
    ----------
    path : str or pathlib.Path
        The ``.RD3`` / ``.RD7`` file (or its ``.RAD``: the ``.RD3``, else ``.RD7``, beside it).
    antenna_freq_hz : float or None
        Antenna centre frequency, Hz, overriding the frequency named in ``ANTENNAS``
        (``"500 MHz shielded"``).

    Returns
    -------
    Recording
        ``traces`` float32 (n_traces, SAMPLES), the integer samples as they are;
        ``dt_ns = 1000 / FREQUENCY`` (the sampling frequency, MHz); ``range_ns`` from
        ``TIMEWINDOW`` (else ``SAMPLES * dt_ns``); ``trace_spacing_m = DISTANCE INTERVAL`` when
        it is > 0 (and ``DISTANCE FLAG`` is not 0), else None; no positions (MALA keeps them in
        a separate ``.COR`` file); ``time_zero_sample = 0`` (``SIGNAL POSITION`` is kept in
        the header); ``antenna_offset_m`` from ``ANTENNA SEPARATION``.

    Raises
    ------
    RecordingFormatError
        When the ``.RAD`` is missing or lacks SAMPLES / FREQUENCY, when the data are not a
        whole number of traces, or hold another number of traces than ``LAST TRACE``.
    """
    path = Path(path)
    if path.suffix.lower() == ".rad":
        path = companion(path, (".rd3", ".rd7"), "data file")
    suffix = path.suffix.lower()
    if suffix not in SAMPLE_DTYPES:
        raise RecordingFormatError(f"{path}: a MALA data file ends in .rd3 or .rd7")
    rad_path = companion(path, (".rad",), ".RAD header")
    rad = parse_text_header(read_bytes(rad_path, ".RAD header").decode("latin-1"), ":")
    n_samples = header_number(rad, "SAMPLES", rad_path)
    if not (n_samples >= 1 and n_samples == int(n_samples)):
        raise RecordingFormatError(f"{rad_path}: SAMPLES = {rad['SAMPLES']!r} is not a count")
    n_samples = int(n_samples)
    fs_mhz = header_number(rad, "FREQUENCY", rad_path)
    if not (math.isfinite(fs_mhz) and fs_mhz > 0):
        raise RecordingFormatError(f"{rad_path}: FREQUENCY = {fs_mhz} MHz is not a sampling rate")
    dt_ns = 1e3 / fs_mhz

    data = read_bytes(path, "MALA data file")
    sample_dtype = SAMPLE_DTYPES[suffix]
    trace_bytes = n_samples * sample_dtype.itemsize
    if not data or len(data) % trace_bytes:
        raise RecordingFormatError(
            f"{path}: truncated: {len(data)} bytes is not a whole, non-zero number of traces of "
            f"{n_samples} samples x {8 * sample_dtype.itemsize} bits"
        )
    n_traces = len(data) // trace_bytes
    declared = header_number(rad, "LAST TRACE", rad_path, default=float(n_traces))
    if declared != n_traces:
        raise RecordingFormatError(
            f"{path}: holds {n_traces} traces, its .RAD says LAST TRACE = {rad['LAST TRACE']}"
        )
    traces = np.frombuffer(data, sample_dtype).reshape(n_traces, n_samples).astype(np.float32)

    header: dict[str, object] = {"file": str(path), "rad_file": str(rad_path), **rad}
    spacing = header_number(rad, "DISTANCE INTERVAL", rad_path, default=0.0)
    distance_flag = header_number(rad, "DISTANCE FLAG", rad_path, default=1.0)
    from_file = freq_from_text(rad.get("ANTENNAS", ""))
    return make_recording(
        path,
        traces=traces,
        dt_ns=dt_ns,
        time_zero_sample=0.0,
        antenna_freq_hz=antenna_freq(from_file, antenna_freq_hz, header),
        antenna_offset_m=abs(header_number(rad, "ANTENNA SEPARATION", rad_path, default=0.0)),
        trace_spacing_m=spacing if spacing > 0 and distance_flag != 0 else None,
        x_m=None,
        y_m=None,
        bits=8 * sample_dtype.itemsize,
        range_ns=header_number(rad, "TIMEWINDOW", rad_path, default=n_samples * dt_ns),
        format=RecordingFormat.RD3,
        header=header,
    )
