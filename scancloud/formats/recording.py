"""The :class:`Recording` every reader returns, its format, its error, and the checks they share.

A recording is one GPR profile as the instrument wrote it: traces (time last), the time
sampling, the antenna and where the traces were taken when the file says so. Readers convert
units (ns, m, Hz) and remove the binary offset of unsigned samples; they do not process the
traces (no gain, no dewow, no time-zero shift).
"""

from __future__ import annotations

import importlib
import math
import re
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import numpy.typing as npt

DEFAULT_ANTENNA_FREQ_HZ = 500e6
"""Antenna centre frequency a reader uses when neither the file nor the caller gives one, Hz.

The header of the recording then says ``antenna_freq_from = "default"``.
"""

_FREQ_IN_TEXT = re.compile(r"(\d+(?:\.\d+)?)\s*(MHZ|GHZ)", re.IGNORECASE)
_GHZ = "GHZ"


class RecordingFormat(Enum):
    """File formats of GPR recordings that :func:`scancloud.formats.read_recording` reads."""

    DZT = "dzt"
    """GSSI SIR (RADAN) ``.DZT``."""
    DT1 = "dt1"
    """Sensors & Software pulseEKKO ``.DT1`` with its ``.HD`` text header."""
    RD3 = "rd3"
    """MALA ``.RD3`` (int16) or ``.RD7`` (int32) with its ``.RAD`` text header."""
    SEGY = "segy"
    """SEG-Y (``.sgy``, ``.segy``), read with segyio."""
    GPRMAX = "gprmax"
    """gprMax output (``.out``, ``.h5``), one A-scan or a merged B-scan."""


class RecordingFormatError(ValueError):
    """A file that cannot be read as a recording of the format asked for.

    The message names the file and says what was wrong with it (missing, truncated, a header
    that does not match the format, a companion header file that is not there).
    """


@dataclass(frozen=True, eq=False)
class Recording:
    """One GPR profile read from a file.

    Attributes
    ----------
    traces : ndarray of float32, shape (n_traces, n_samples)
        The samples, time last, in the file's amplitude units (counts for the instruments,
        V/m or A/m for gprMax), zero-centred: the binary offset of unsigned samples is removed.
    dt_ns : float
        Sample interval, ns; finite and > 0.
    time_zero_sample : float
        Sample index (fractional) of time zero as the file declares it; 0 when it declares none.
    antenna_freq_hz : float
        Antenna centre frequency, Hz: from the file, the caller, or
        :data:`DEFAULT_ANTENNA_FREQ_HZ` (``header["antenna_freq_from"]`` says which).
    antenna_offset_m : float
        Transmitter-receiver separation, m (0 when the file gives none).
    trace_spacing_m : float or None
        Distance between consecutive traces, m, when the file (or the caller) gives it.
    x_m, y_m : ndarray of float64, shape (n_traces,), or None
        Antenna (midpoint) positions, m, both given or both None. None when the file holds no
        positions: the caller then places the traces with ``trace_spacing_m``. Formats that
        hold positions along the line only give ``y_m = 0``.
    bits : int
        Bits per sample in the file (8, 16, 32 or 64).
    range_ns : float
        Time window of a trace, ns, as the file declares it (else ``n_samples * dt_ns``).
    format : RecordingFormat
        The format read.
    header : dict of str to Any
        Raw header values (numbers and strings as read) and a few derived entries, for a report.
    """

    traces: npt.NDArray[np.float32]
    dt_ns: float
    time_zero_sample: float
    antenna_freq_hz: float
    antenna_offset_m: float
    trace_spacing_m: float | None
    x_m: npt.NDArray[np.float64] | None
    y_m: npt.NDArray[np.float64] | None
    bits: int
    range_ns: float
    format: RecordingFormat
    header: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        t = self.traces
        if not isinstance(t, np.ndarray) or t.dtype != np.float32 or t.ndim != 2:
            raise ValueError("traces must be a float32 array of shape (n_traces, n_samples)")
        if t.shape[0] < 1 or t.shape[1] < 1:
            raise ValueError(f"traces must hold at least one sample, got shape {t.shape}")
        if not np.isfinite(t).all():
            raise ValueError("traces hold NaN or infinite samples")
        for name in ("dt_ns", "range_ns", "antenna_freq_hz"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0, got {value}")
        if not math.isfinite(self.time_zero_sample):
            raise ValueError(f"time_zero_sample must be finite, got {self.time_zero_sample}")
        offset = self.antenna_offset_m
        if not (math.isfinite(offset) and offset >= 0):
            raise ValueError(f"antenna_offset_m must be finite and >= 0, got {offset}")
        s = self.trace_spacing_m
        if s is not None and not (math.isfinite(s) and s > 0):
            raise ValueError(f"trace_spacing_m must be None or finite and > 0, got {s}")
        if (self.x_m is None) != (self.y_m is None):
            raise ValueError("x_m and y_m must be both given or both None")
        for name in ("x_m", "y_m"):
            p = getattr(self, name)
            if p is None:
                continue
            if not isinstance(p, np.ndarray) or p.dtype != np.float64 or p.shape != t.shape[:1]:
                raise ValueError(f"{name} must be float64 of shape ({t.shape[0]},)")
            if not np.isfinite(p).all():
                raise ValueError(f"{name} holds NaN or infinite positions")
        if self.bits not in (8, 16, 32, 64):
            raise ValueError(f"bits must be 8, 16, 32 or 64, got {self.bits}")
        if not isinstance(self.format, RecordingFormat):
            raise ValueError(f"format must be a RecordingFormat, got {self.format!r}")

    @property
    def n_traces(self) -> int:
        """Number of traces."""
        return int(self.traces.shape[0])

    @property
    def n_samples(self) -> int:
        """Samples per trace."""
        return int(self.traces.shape[1])


def import_reader(module: str, what: str) -> ModuleType:
    """Import the library a reader needs when it runs (a dependency of the project).

    Raises
    ------
    ImportError
        Naming the format and the package when it is not installed.
    """
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise ImportError(
            f"reading {what} needs {module}: pip install {module} (a dependency of scancloud: "
            "reinstall it)"
        ) from exc


def make_recording(path: Path, **fields: Any) -> Recording:
    """Build a :class:`Recording`, turning an invalid value into an error that names the file.

    Parameters
    ----------
    path : pathlib.Path
        The file read.
    **fields
        The fields of :class:`Recording`.

    Returns
    -------
    Recording

    Raises
    ------
    RecordingFormatError
        When a field is invalid (a zero time window, positions of the wrong length, ...).
    """
    try:
        return Recording(**fields)
    except ValueError as exc:
        raise RecordingFormatError(f"{path}: {exc}") from exc


def read_bytes(path: Path, what: str) -> bytes:
    """The bytes of a file, or a :class:`RecordingFormatError` that says which file is missing.

    Parameters
    ----------
    path : pathlib.Path
        File to read.
    what : str
        What the file is, for the message (``"DZT file"``).

    Returns
    -------
    bytes
    """
    try:
        return path.read_bytes()
    except OSError as exc:
        raise RecordingFormatError(f"{path}: cannot read the {what}: {exc.strerror}") from exc


def companion(path: Path, suffixes: tuple[str, ...], what: str) -> Path:
    """The file beside ``path`` with the same stem and one of ``suffixes`` (any letter case).

    Parameters
    ----------
    path : pathlib.Path
        The data file.
    suffixes : tuple of str
        Suffixes to try in order, with the dot (``(".hd",)``).
    what : str
        What the companion is, for the message.

    Returns
    -------
    pathlib.Path
        The first companion found.

    Raises
    ------
    RecordingFormatError
        When none is there.
    """
    for suffix in suffixes:
        for candidate in (path.with_suffix(suffix.lower()), path.with_suffix(suffix.upper())):
            if candidate.is_file():
                return candidate
        # another mix of letter cases (.Hd): look through the folder once
        if path.parent.is_dir():
            for candidate in path.parent.iterdir():
                if candidate.stem == path.stem and candidate.suffix.lower() == suffix.lower():
                    return candidate
    names = " or ".join(path.with_suffix(s.upper()).name for s in suffixes)
    raise RecordingFormatError(f"{path}: its {what} {names} is not beside it")


def parse_text_header(text: str, sep: str) -> dict[str, str]:
    """``KEY <sep> value`` lines of a text header, keys upper-case and stripped.

    Parameters
    ----------
    text : str
        The header text.
    sep : str
        The separator between key and value (``"="`` for ``.HD``, ``":"`` for ``.RAD``).

    Returns
    -------
    dict of str to str
        Values stripped; lines without the separator are left out; the first of a repeated
        key wins.
    """
    out: dict[str, str] = {}
    for line in text.splitlines():
        key, found, value = line.partition(sep)
        key = key.strip().upper()
        if found and key and key not in out:
            out[key] = value.strip()
    return out


def header_number(
    values: dict[str, str], key: str, path: Path, default: float | None = None
) -> float:
    """A number of a text header, or an error naming the key and the file.

    Parameters
    ----------
    values : dict of str to str
        The parsed header (:func:`parse_text_header`).
    key : str
        The key, upper-case.
    path : pathlib.Path
        The header file, for the message.
    default : float or None
        Value when the key is absent or blank; None makes the key required.

    Returns
    -------
    float
    """
    raw = values.get(key, "")
    if raw == "":
        if default is None:
            raise RecordingFormatError(f"{path}: the header has no {key}")
        return default
    try:
        return float(raw.split()[0])
    except ValueError as exc:
        raise RecordingFormatError(f"{path}: {key} = {raw!r} is not a number") from exc


def freq_from_text(text: str) -> float | None:
    """Antenna frequency written in a name such as ``"500 MHz shielded"`` or ``"1.6GHz"``.

    Parameters
    ----------
    text : str
        The antenna name or description.

    Returns
    -------
    float or None
        The frequency, Hz, or None when the text names none.

    Examples
    --------
    >>> freq_from_text("MALA 500 MHz shielded")
    500000000.0
    >>> freq_from_text("1.6GHz") / 1e9
    1.6
    """
    m = _FREQ_IN_TEXT.search(text)
    if m is None:
        return None
    scale = 1e9 if m.group(2).upper() == _GHZ else 1e6
    return float(m.group(1)) * scale


def antenna_freq(
    from_file_hz: float | None, from_caller_hz: float | None, header: dict[str, Any]
) -> float:
    """The antenna frequency to use: the caller's, else the file's, else the default.

    Parameters
    ----------
    from_file_hz : float or None
        What the file says, Hz (None, 0 or NaN: nothing).
    from_caller_hz : float or None
        What the caller says, Hz; it wins.
    header : dict
        The recording's header: ``antenna_freq_from`` is set to ``"caller"``, ``"file"`` or
        ``"default"``.

    Returns
    -------
    float, Hz
    """
    if from_caller_hz is not None:
        header["antenna_freq_from"] = "caller"
        return float(from_caller_hz)
    if from_file_hz is not None and math.isfinite(from_file_hz) and from_file_hz > 0:
        header["antenna_freq_from"] = "file"
        return float(from_file_hz)
    header["antenna_freq_from"] = "default"
    return DEFAULT_ANTENNA_FREQ_HZ
