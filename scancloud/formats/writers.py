"""Writers of small DZT, DT1/HD and RD3/RAD files that follow the formats byte for byte.

They exist to test the readers on files whose every value is known, and to hand a reader a
well-formed file when a real one is not at hand. They pack the layouts with :mod:`struct`
field by field from the format descriptions, independently of the readers' numpy layouts, so
that a mistake in one does not hide in the other.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import numpy.typing as npt

DZT_HEADER_BYTES = 1024
_DZT_FIXED = struct.Struct("<5H5fHII7H6f3xBh2H2fBB14sBB12sH")  # the 128-byte tagRFHeader
_DZT_DTYPES = {8: np.dtype("u1"), 16: np.dtype("<u2"), 32: np.dtype("<i4")}
_DT1_TRACE_HEADER = struct.Struct("<8f3d11f28s")  # 128 bytes
_DT1_DTYPES = {2: np.dtype("<i2"), 4: np.dtype("<i4")}
_MALA_DTYPES = {".rd3": np.dtype("<i2"), ".rd7": np.dtype("<i4")}


def _as_samples(samples: npt.ArrayLike, dtype: np.dtype) -> np.ndarray:
    """``samples`` as ``dtype``, refusing values that do not fit or are not integers."""
    a = np.asarray(samples)
    info = np.iinfo(dtype)
    if a.size and (not np.array_equal(a, np.round(a)) or a.min() < info.min or a.max() > info.max):
        raise ValueError(f"samples must be integers in [{info.min}, {info.max}] for {dtype}")
    return a.astype(dtype)


def write_dzt(
    path: str | Path,
    samples: npt.ArrayLike,
    *,
    range_ns: float,
    bits: int = 16,
    spm: float = 0.0,
    sps: float = 0.0,
    mpm: float = 0.0,
    position_ns: float = 0.0,
    epsr: float = 1.0,
    antenna: str = "400MHz",
    zero: int = 0,
    system: int = 3,
) -> Path:
    """Write a GSSI ``.DZT`` file.

    Parameters
    ----------
    path : str or pathlib.Path
        File to write.
    samples : array_like of int, shape (n_scans, n_samples) or (n_scans, n_channels, n_samples)
        Raw sample words as stored: unsigned for 8 and 16 bits (zero at 128 / 32768), signed
        for 32 bits.
    range_ns : float
        Time window ``rhf_range``, ns.
    bits : int
        Bits per sample, 8, 16 or 32.
    spm, sps, mpm : float
        Scans per metre, scans per second, metres per mark.
    position_ns : float
        ``rhf_position``, ns.
    epsr : float
        ``rhf_epsr``.
    antenna : str
        Antenna code written in every channel header (at most 14 bytes).
    zero : int
        ``rh_zero``.
    system : int
        GSSI system code, stored in the top 5 bits of ``rh_version`` (3: SIR 3000).

    Returns
    -------
    pathlib.Path
        The file written: ``1024 * n_channels`` header bytes (``rh_data = 1024 * n_channels``)
        then the scans, each the traces of channels 0, 1, ... in turn.
    """
    if bits not in _DZT_DTYPES:
        raise ValueError(f"bits must be 8, 16 or 32, got {bits}")
    raw = _as_samples(samples, _DZT_DTYPES[bits])
    if raw.ndim == 2:
        raw = raw[:, None, :]
    if raw.ndim != 3:
        raise ValueError("samples must be (n_scans, n_samples) or (n_scans, n_channels, n_samples)")
    _, nchan, nsamp = raw.shape
    fixed = _DZT_FIXED.pack(
        0x00FF,  # rh_tag
        DZT_HEADER_BYTES * nchan,  # rh_data
        nsamp,  # rh_nsamp
        bits,  # rh_bits
        zero,  # rh_zero
        sps,  # rhf_sps
        spm,  # rhf_spm
        mpm,  # rhf_mpm
        position_ns,  # rhf_position
        range_ns,  # rhf_range
        0,  # rh_npass
        0,  # rhb_cdt (no date)
        0,  # rhb_mdt
        0,  # rh_rgain
        0,  # rh_nrgain
        0,  # rh_text
        0,  # rh_ntext
        0,  # rh_proc
        0,  # rh_nproc
        nchan,  # rh_nchan
        epsr,  # rhf_epsr
        0.0,  # rhf_top
        0.0,  # rhf_depth
        0.0,  # rh_xstart
        0.0,  # rh_xend
        0.0,  # rhf_servo_level
        0,  # rh_accomp (after 3 reserved bytes)
        0,  # rh_sconfig
        0,  # rh_spp
        0,  # rh_linenum
        0.0,  # rh_ystart
        0.0,  # rh_yend
        0,  # rh_lineorder
        0,  # rh_dtype
        antenna.encode("ascii"),  # rh_antname
        0,  # rh_pass0TX
        (system << 3) | 1,  # rh_version: system code, GPS flag 1 (none)
        Path(path).stem.encode("ascii")[:12],  # rh_name
        0,  # rh_chksum
    )
    block = fixed.ljust(DZT_HEADER_BYTES, b"\x00")
    out = Path(path)
    out.write_bytes(block * nchan + raw.tobytes())
    return out


def write_dt1(
    path: str | Path,
    samples: npt.ArrayLike,
    *,
    positions: npt.ArrayLike,
    time_window_ns: float,
    timezero_point: float = 1.0,
    step: float = 0.0,
    position_units: str = "m",
    freq_mhz: float | None = 250.0,
    antenna_separation: float = 1.0,
    stacks: int = 4,
    bytes_per_point: int = 2,
) -> tuple[Path, Path]:
    """Write a pulseEKKO ``.DT1`` file and its ``.HD`` beside it.

    Parameters
    ----------
    path : str or pathlib.Path
        The ``.DT1`` to write; the ``.HD`` gets its stem.
    samples : array_like of int, shape (n_traces, n_points)
        Samples, int16 (``bytes_per_point = 2``) or int32 (4).
    positions : array_like of float, shape (n_traces,)
        Trace positions in ``position_units``, written in the trace headers.
    time_window_ns : float
        ``TOTAL TIME WINDOW`` and the trace headers' time window, ns.
    timezero_point : float
        ``TIMEZERO AT POINT`` (points counted from 1).
    step : float
        ``STEP SIZE USED``, in ``position_units``.
    position_units : str
        ``POSITION UNITS``.
    freq_mhz : float or None
        ``NOMINAL FREQUENCY``, MHz; None leaves the key out.
    antenna_separation : float
        ``ANTENNA SEPARATION``, in ``position_units``.
    stacks : int
        ``NUMBER OF STACKS`` and the trace headers' stacks.
    bytes_per_point : int
        2 or 4.

    Returns
    -------
    (pathlib.Path, pathlib.Path)
        The ``.DT1`` and the ``.HD`` written.
    """
    if bytes_per_point not in _DT1_DTYPES:
        raise ValueError(f"bytes_per_point must be 2 or 4, got {bytes_per_point}")
    data = _as_samples(samples, _DT1_DTYPES[bytes_per_point])
    pos = np.asarray(positions, dtype=np.float64)
    n_traces, n_points = data.shape
    if pos.shape != (n_traces,):
        raise ValueError(f"positions must have shape ({n_traces},)")
    dt1 = Path(path)
    with dt1.open("wb") as f:
        for k in range(n_traces):
            f.write(
                _DT1_TRACE_HEADER.pack(
                    k + 1,  # trace number
                    pos[k],  # position
                    n_points,  # points per trace
                    0.0,  # topography
                    0.0,  # not used
                    bytes_per_point,  # bytes per point
                    time_window_ns,  # time window
                    stacks,  # stacks
                    0.0,  # GPS x (float64)
                    0.0,  # GPS y (float64)
                    0.0,  # GPS z (float64)
                    0.0,  # receiver x
                    0.0,  # receiver y
                    0.0,  # receiver z
                    0.0,  # transmitter x
                    0.0,  # transmitter y
                    0.0,  # transmitter z
                    0.0,  # time-zero adjustment
                    0.0,  # zero flag: data ok
                    1.0,  # channels
                    0.0,  # time of day, s
                    0.0,  # comment flag
                    b"",  # comment, 28 bytes
                )
            )
            f.write(data[k].tobytes())
    lines = [
        "1234",
        "Data Collected with pulseEKKO (scancloud.formats.writers)",
        "2026-01-01",
        f"NUMBER OF TRACES   = {n_traces}",
        f"NUMBER OF PTS/TRC  = {n_points}",
        f"TIMEZERO AT POINT  = {timezero_point!r}",
        f"TOTAL TIME WINDOW  = {time_window_ns!r}",
        f"STARTING POSITION  = {pos[0]!r}",
        f"FINAL POSITION     = {pos[-1]!r}",
        f"STEP SIZE USED     = {step!r}",
        f"POSITION UNITS     = {position_units}",
    ]
    if freq_mhz is not None:
        lines.append(f"NOMINAL FREQUENCY  = {freq_mhz!r}")
    lines += [
        f"ANTENNA SEPARATION = {antenna_separation!r}",
        "PULSER VOLTAGE (V) = 400",
        f"NUMBER OF STACKS   = {stacks}",
        "SURVEY MODE        = Reflection",
    ]
    hd = dt1.with_suffix(".HD")
    hd.write_text("\r\n".join(lines) + "\r\n", encoding="ascii", newline="")
    return dt1, hd


def write_rd3(
    path: str | Path,
    samples: npt.ArrayLike,
    *,
    sampling_freq_mhz: float,
    distance_interval_m: float = 0.0,
    antennas: str = "500 MHz shielded",
    antenna_separation_m: float = 0.18,
    last_trace: int | None = None,
) -> tuple[Path, Path]:
    """Write a MALA ``.RD3`` (int16) or ``.RD7`` (int32) file and its ``.RAD`` beside it.

    Parameters
    ----------
    path : str or pathlib.Path
        The data file to write, ending in ``.rd3`` or ``.rd7`` (any case).
    samples : array_like of int, shape (n_traces, n_samples)
        Samples, int16 for ``.rd3``, int32 for ``.rd7``.
    sampling_freq_mhz : float
        ``FREQUENCY``: the sampling frequency, MHz.
    distance_interval_m : float
        ``DISTANCE INTERVAL``, m (``DISTANCE FLAG`` is 1 when > 0).
    antennas : str
        ``ANTENNAS``.
    antenna_separation_m : float
        ``ANTENNA SEPARATION``, m.
    last_trace : int or None
        ``LAST TRACE``; None writes the number of traces.

    Returns
    -------
    (pathlib.Path, pathlib.Path)
        The data file and the ``.RAD`` written.
    """
    data_path = Path(path)
    suffix = data_path.suffix.lower()
    if suffix not in _MALA_DTYPES:
        raise ValueError(f"a MALA data file ends in .rd3 or .rd7, got {data_path.name}")
    data = _as_samples(samples, _MALA_DTYPES[suffix])
    n_traces, n_samples = data.shape
    data_path.write_bytes(data.tobytes())
    window = n_samples * 1e3 / sampling_freq_mhz
    values = {
        "SAMPLES": f"{n_samples}",
        "FREQUENCY": f"{sampling_freq_mhz:.6f}",
        "FREQUENCY STEPS": "1",
        "SIGNAL POSITION": "0.000000",
        "RAW SIGNAL POSITION": "0",
        "DISTANCE FLAG": "1" if distance_interval_m > 0 else "0",
        "TIME FLAG": "0" if distance_interval_m > 0 else "1",
        "PROGRAM FLAG": "0",
        "EXTERNAL FLAG": "0",
        "TIME INTERVAL": "0.000000",
        "DISTANCE INTERVAL": f"{distance_interval_m:.6f}",
        "OPERATOR": "",
        "CUSTOMER": "",
        "SITE": "",
        "ANTENNAS": antennas,
        "ANTENNA ORIENTATION": "NOT VALID FIELD",
        "ANTENNA SEPARATION": f"{antenna_separation_m:.6f}",
        "COMMENT": "",
        "TIMEWINDOW": f"{window:.6f}",
        "STACKS": "1",
        "STACK EXPONENT": "0",
        "STACKING TIME": "0.000000",
        "LAST TRACE": f"{n_traces if last_trace is None else last_trace}",
        "STOP POSITION": f"{(n_traces - 1) * distance_interval_m:.6f}",
        "SYSTEM CALIBRATION": "0.00000",
        "START POSITION": "0.000000",
    }
    rad = data_path.with_suffix(".rad" if data_path.suffix.islower() else ".RAD")
    text = "".join(f"{key}:{value}\r\n" for key, value in values.items())
    rad.write_text(text, encoding="ascii", newline="")
    return data_path, rad
