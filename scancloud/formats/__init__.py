"""Readers of GPR recordings: GSSI DZT, pulseEKKO DT1/HD, MALA RD3/RAD, SEG-Y, gprMax.

:func:`read_recording` picks the reader by the file's extension (or ``fmt``) and returns a
:class:`Recording`. The package imports numpy only; segyio and h5py are imported by the SEG-Y
and gprMax readers when they run. ``docs/formats.md`` describes each format.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from scancloud.formats.dt1 import read_dt1
from scancloud.formats.dzt import read_dzt
from scancloud.formats.gprmax_out import read_gprmax
from scancloud.formats.rd3 import read_rd3
from scancloud.formats.recording import (
    DEFAULT_ANTENNA_FREQ_HZ,
    Recording,
    RecordingFormat,
    RecordingFormatError,
)
from scancloud.formats.segy import read_segy

__all__ = [
    "DEFAULT_ANTENNA_FREQ_HZ",
    "EXTENSIONS",
    "Recording",
    "RecordingFormat",
    "RecordingFormatError",
    "format_of",
    "read_dt1",
    "read_dzt",
    "read_gprmax",
    "read_rd3",
    "read_recording",
    "read_segy",
]

EXTENSIONS = {
    ".dzt": RecordingFormat.DZT,
    ".dt1": RecordingFormat.DT1,
    ".hd": RecordingFormat.DT1,
    ".rd3": RecordingFormat.RD3,
    ".rd7": RecordingFormat.RD3,
    ".rad": RecordingFormat.RD3,
    ".sgy": RecordingFormat.SEGY,
    ".segy": RecordingFormat.SEGY,
    ".out": RecordingFormat.GPRMAX,
    ".h5": RecordingFormat.GPRMAX,
}
"""Format of each file extension (lower-case); a header file reads the data file beside it."""

_READERS: dict[RecordingFormat, Callable[..., Recording]] = {
    RecordingFormat.DZT: read_dzt,
    RecordingFormat.DT1: read_dt1,
    RecordingFormat.RD3: read_rd3,
    RecordingFormat.SEGY: read_segy,
    RecordingFormat.GPRMAX: read_gprmax,
}


def format_of(path: str | Path, fmt: RecordingFormat | str | None = None) -> RecordingFormat:
    """The format of a recording: ``fmt`` when given, else by the file's extension.

    Parameters
    ----------
    path : str or pathlib.Path
        The file.
    fmt : RecordingFormat or str or None
        The format, or its value (``"dzt"``, ``"dt1"``, ``"rd3"``, ``"segy"``, ``"gprmax"``,
        any letter case).

    Returns
    -------
    RecordingFormat

    Raises
    ------
    RecordingFormatError
        When ``fmt`` is not a format, or the extension is not one of :data:`EXTENSIONS`.
    """
    path = Path(path)
    if isinstance(fmt, RecordingFormat):
        return fmt
    known = ", ".join(f.value for f in RecordingFormat)
    if fmt is not None:
        try:
            return RecordingFormat(str(fmt).lower())
        except ValueError:
            raise RecordingFormatError(f"{path}: unknown format {fmt!r} (one of {known})") from None
    try:
        return EXTENSIONS[path.suffix.lower()]
    except KeyError:
        raise RecordingFormatError(
            f"{path}: unknown extension {path.suffix!r}: give fmt (one of {known}) or use one of "
            f"{', '.join(EXTENSIONS)}"
        ) from None


def read_recording(
    path: str | Path, fmt: RecordingFormat | str | None = None, **options: Any
) -> Recording:
    """Read a GPR recording of any supported format.

    Parameters
    ----------
    path : str or pathlib.Path
        The data file (``.DZT``, ``.DT1``, ``.RD3``/``.RD7``, ``.sgy``/``.segy``,
        ``.out``/``.h5``) or the header beside it (``.HD``, ``.RAD``).
    fmt : RecordingFormat or str or None
        Format to read the file as; None picks it by extension (:func:`format_of`).
    **options
        Keyword options of the format's reader: ``channel``, ``blank_samples`` (DZT),
        ``dt_ns`` (SEG-Y), ``component``, ``rx`` (gprMax), ``trace_spacing_m`` (SEG-Y, gprMax),
        ``antenna_freq_hz`` (all).

    Returns
    -------
    Recording
        Traces float32 (n_traces, n_samples), time last, and their sampling and geometry.

    Raises
    ------
    RecordingFormatError
        When the format is unknown, the file or its companion header is missing, the file is
        truncated or its header does not match the format. The message names the file.
    ImportError
        When the SEG-Y (segyio) or gprMax (h5py) reader lacks its optional dependency.
    TypeError
        When an option is not one of the reader's.

    Examples
    --------
    >>> rec = read_recording("tests/data/gssi/FILE____032.DZT")  # doctest: +SKIP
    >>> rec.traces.shape, rec.dt_ns, rec.trace_spacing_m  # doctest: +SKIP
    ((1040, 512), 0.09375, 0.02)
    """
    return _READERS[format_of(path, fmt)](Path(path), **options)
