"""GSSI SIR ``.DZT`` recordings (SIR 2000/3000/4000/20/30, StructureScan, UtilityScan).

Layout (little-endian): one 1024-byte header per channel, then the scans. The first 128 bytes
of a header are fixed fields (:data:`HEADER_DTYPE`); the data start at ``1024 * rh_data``
when ``rh_data < 1024`` and at ``1024 * rh_nchan`` otherwise (as readgssi and GSSI's own
readers do). Each scan holds ``rh_nchan`` traces of ``rh_nsamp`` samples one after the other,
8-bit unsigned, 16-bit unsigned or 32-bit signed integers (``rh_bits``).
"""

from __future__ import annotations

import datetime as dt
import math
from pathlib import Path

import numpy as np

from scancloud.formats.dzg import GpsFileError, read_dzg, trace_positions_from_fixes
from scancloud.formats.recording import (
    Recording,
    RecordingFormat,
    RecordingFormatError,
    antenna_freq,
    freq_from_text,
    make_recording,
    read_bytes,
)

HEADER_BYTES = 1024
"""Size of one channel header, bytes."""

MAX_CHANNELS = 8
"""Most channels a DZT header may declare before we call it not a DZT file."""

_HEADER_FIELDS = (
    ("rh_tag", "<u2", 0),
    ("rh_data", "<u2", 2),
    ("rh_nsamp", "<u2", 4),
    ("rh_bits", "<u2", 6),
    ("rh_zero", "<u2", 8),
    ("rhf_sps", "<f4", 10),
    ("rhf_spm", "<f4", 14),
    ("rhf_mpm", "<f4", 18),
    ("rhf_position", "<f4", 22),
    ("rhf_range", "<f4", 26),
    ("rh_npass", "<u2", 30),
    ("rhb_cdt", "<u4", 32),
    ("rhb_mdt", "<u4", 36),
    ("rh_rgain", "<u2", 40),
    ("rh_nrgain", "<u2", 42),
    ("rh_text", "<u2", 44),
    ("rh_ntext", "<u2", 46),
    ("rh_proc", "<u2", 48),
    ("rh_nproc", "<u2", 50),
    ("rh_nchan", "<u2", 52),
    ("rhf_epsr", "<f4", 54),
    ("rhf_top", "<f4", 58),
    ("rhf_depth", "<f4", 62),
    ("rh_xstart", "<f4", 66),
    ("rh_xend", "<f4", 70),
    ("rhf_servo_level", "<f4", 74),
    ("rh_accomp", "u1", 81),
    ("rh_sconfig", "<i2", 82),
    ("rh_spp", "<u2", 84),
    ("rh_linenum", "<u2", 86),
    ("rh_ystart", "<f4", 88),
    ("rh_yend", "<f4", 92),
    ("rh_lineorder", "u1", 96),
    ("rh_dtype", "u1", 97),
    ("rh_antname", "S14", 98),
    ("rh_pass0tx", "u1", 112),
    ("rh_version", "u1", 113),
    ("rh_name", "S12", 114),
    ("rh_chksum", "<u2", 126),
)
"""(name, numpy type, byte offset) of each fixed field of a DZT channel header."""

HEADER_DTYPE = np.dtype(
    {
        "names": [name for name, _, _ in _HEADER_FIELDS],
        "formats": [kind for _, kind, _ in _HEADER_FIELDS],
        "offsets": [offset for _, _, offset in _HEADER_FIELDS],
        "itemsize": HEADER_BYTES,
    }
)
"""The fixed fields of a DZT channel header (byte offsets of GSSI's ``tagRFHeader``).

``rhf_sps`` scans per second, ``rhf_spm`` scans per metre, ``rhf_mpm`` metres per mark,
``rhf_position`` position of the first sample (ns), ``rhf_range`` time window (ns),
``rhf_epsr`` relative permittivity set in the unit, ``rh_antname`` antenna code, ``rh_version``
the system code (top 5 bits) and GPS flag (low 3 bits), ``rhb_cdt``/``rhb_mdt`` creation and
modification dates (FAT-style bit fields).
"""

SAMPLE_DTYPES = {8: np.dtype("u1"), 16: np.dtype("<u2"), 32: np.dtype("<i4")}
"""Sample type of each ``rh_bits``: 8 and 16 bits unsigned, 32 bits signed (as readgssi)."""

BINARY_OFFSETS = {8: 128.0, 16: 32768.0, 32: 0.0}
"""Value of a zero sample for each ``rh_bits``, removed so that the traces are zero-centred."""

ANTENNA_FREQ_MHZ = {
    "3207": 100.0, "3207AP": 100.0, "5106": 200.0, "5106A": 200.0, "50270": 270.0,
    "50270S": 270.0, "50300": 300.0, "D50300": 300.0, "350HS": 350.0, "D400HS": 350.0,
    "5103": 400.0, "5103A": 400.0, "50400": 400.0, "50400S": 400.0, "3102": 500.0,
    "D50800": 800.0, "3101": 900.0, "3101A": 900.0, "51600": 1600.0, "51600S": 1600.0,
    "SS MINI": 1600.0, "62000": 2000.0, "62000-003": 2000.0, "42000S": 2000.0, "4105NR": 2000.0,
    "62300": 2300.0, "62300XT": 2300.0, "52600": 2600.0, "52600S": 2600.0,
    "SSMINIXT": 2700.0, "1.5/1.6GHz": 1500.0, "300/800D": 300.0,
}  # fmt: skip
"""Centre frequency of common GSSI antenna model codes, MHz (codes naming no frequency).

A name that states its frequency (``"400MHz"``, ``"1.5/1.6GHz"``) is read from the name.
"""

SYSTEMS = {
    0: "synthetic/gprMax", 2: "SIR 2000", 3: "SIR 3000", 4: "TerraVision", 6: "SIR 20",
    7: "StructureScan Mini", 8: "SIR 4000", 9: "SIR 30", 12: "UtilityScan DF", 13: "HS",
    14: "StructureScan Mini XT",
}  # fmt: skip
"""GSSI control units by the system code of ``rh_version``."""

_MINI_XT = 14
_MINI_XT_MHZ = 2700.0


def read_dzt(
    path: str | Path,
    *,
    channel: int = 0,
    blank_samples: int = 2,
    antenna_freq_hz: float | None = None,
    gps: bool = True,
) -> Recording:
    """Read one channel of a GSSI ``.DZT`` file (and its GPS, from the ``.DZG`` beside it).

    Parameters
    ----------
    path : str or pathlib.Path
        The ``.DZT`` file.
    channel : int
        Channel to read, ``0 .. rh_nchan - 1``.
    blank_samples : int
        Leading samples of each trace set to 0: SIR 3000 and later units write the scan number
        in sample 0 and the user mark in sample 1 (readgssi reads its marks from sample 1 and
        leaves both in its array). 0 keeps the file's values.
    antenna_freq_hz : float or None
        Antenna centre frequency, Hz, overriding what the header's antenna code says.
    gps : bool
        Place the traces by the GPS fixes of the ``.DZG`` file of the same name, when there is
        one (:mod:`scancloud.formats.dzg`); False ignores it.

    Returns
    -------
    Recording
        ``traces`` float32 (n_scans, rh_nsamp) with the binary offset removed (128 for 8-bit,
        32768 for 16-bit data; 32-bit data are signed and kept as they are). ``dt_ns =
        rhf_range / rh_nsamp``; ``trace_spacing_m = 1 / rhf_spm`` when ``rhf_spm > 0``, else
        None; positions in metres east and north of the first fix when a DZG file is used
        (``header["gps_file"]`` names it, ``header["gps_fixes"]`` counts its fixes), else
        none (``x_m = y_m = None``); ``antenna_offset_m = 0``.
        ``time_zero_sample = rh_zero`` when it lies inside the trace (readgssi's default
        time zero), else 0; the 8-bit binary offset 128 there is not a time zero.
        ``header`` holds the fixed header fields, the decoded dates, the antenna and system
        names, ``marks`` (trace indices whose sample 1 is not 0, dropped when every trace has
        one, as readgssi does) and ``data_offset``.

    Raises
    ------
    RecordingFormatError
        When the file is missing, shorter than its header, declares impossible values (bits
        other than 8/16/32, no channel, no samples, a non-positive time window) or does not
        hold a whole number of scans.

    Notes
    -----
    Float32 holds integers exactly up to ``2**24``: 32-bit samples beyond that are rounded.
    """
    path = Path(path)
    data = read_bytes(path, "DZT file")
    if len(data) < HEADER_BYTES:
        raise RecordingFormatError(
            f"{path}: {len(data)} bytes, shorter than the {HEADER_BYTES}-byte DZT header"
        )
    first = np.frombuffer(data, HEADER_DTYPE, count=1)[0]
    nsamp, bits, nchan = int(first["rh_nsamp"]), int(first["rh_bits"]), int(first["rh_nchan"])
    if bits not in SAMPLE_DTYPES:
        raise RecordingFormatError(f"{path}: rh_bits = {bits} is not 8, 16 or 32: not a DZT file")
    if not 1 <= nchan <= MAX_CHANNELS:
        raise RecordingFormatError(f"{path}: rh_nchan = {nchan} channels: not a DZT file")
    if nsamp < 1:
        raise RecordingFormatError(f"{path}: rh_nsamp = 0 samples per trace: not a DZT file")
    range_ns = float(first["rhf_range"])
    if not (math.isfinite(range_ns) and range_ns > 0):
        raise RecordingFormatError(f"{path}: rhf_range = {range_ns} ns: not a DZT time window")
    if not 0 <= channel < nchan:
        raise RecordingFormatError(f"{path}: channel {channel} asked, the file has {nchan}")
    rh_data = int(first["rh_data"])
    offset = HEADER_BYTES * (rh_data if rh_data < HEADER_BYTES else nchan)
    if offset < HEADER_BYTES * nchan:
        raise RecordingFormatError(
            f"{path}: rh_data = {rh_data} puts the samples inside the {nchan} channel header(s)"
        )
    if len(data) < offset:
        raise RecordingFormatError(
            f"{path}: truncated: {len(data)} bytes, shorter than its {offset}-byte header"
        )
    sample_dtype = SAMPLE_DTYPES[bits]
    scan_bytes = nsamp * nchan * sample_dtype.itemsize
    body = len(data) - offset
    if body == 0 or body % scan_bytes:
        raise RecordingFormatError(
            f"{path}: truncated: {body} bytes of samples is not a whole, non-zero number of "
            f"scans of {scan_bytes} bytes ({nchan} channel(s) x {nsamp} samples x {bits} bits)"
        )
    raw = np.frombuffer(data, sample_dtype, offset=offset).reshape(-1, nchan, nsamp)[:, channel]
    traces = raw.astype(np.float32) - np.float32(BINARY_OFFSETS[bits])
    marks = _marks(raw)
    if blank_samples:
        traces[:, :blank_samples] = 0.0

    chan = np.frombuffer(data, HEADER_DTYPE, count=1, offset=HEADER_BYTES * channel)[0]
    header = _header_dict(first, chan)
    header |= {
        "file": str(path),
        "channel": channel,
        "data_offset": offset,
        "n_scans": int(raw.shape[0]),
        "marks": marks,
        "blank_samples": blank_samples,
    }
    from_file = _antenna_freq_hz(str(header["antenna"]), int(header["system"]))
    freq = antenna_freq(from_file, antenna_freq_hz, header)
    x_m = y_m = None
    dzg = _gps_file(path) if gps else None
    if dzg is not None:
        try:
            fixes = read_dzg(dzg)
        except GpsFileError as exc:
            raise RecordingFormatError(f"{path}: its GPS file {exc}") from None
        x_m, y_m = trace_positions_from_fixes(fixes, int(raw.shape[0]))
        header |= {"gps_file": str(dzg), "gps_fixes": int(fixes.scan.size)}
    spm = float(first["rhf_spm"])
    zero = int(first["rh_zero"])
    zero_is_time = 0 <= zero < nsamp and not (bits == 8 and zero == BINARY_OFFSETS[8])
    return make_recording(
        path,
        traces=traces,
        dt_ns=range_ns / nsamp,
        time_zero_sample=float(zero) if zero_is_time else 0.0,
        antenna_freq_hz=freq,
        antenna_offset_m=0.0,
        trace_spacing_m=1.0 / spm if math.isfinite(spm) and spm > 0 else None,
        x_m=x_m,
        y_m=y_m,
        bits=bits,
        range_ns=range_ns,
        format=RecordingFormat.DZT,
        header=header,
    )


def _gps_file(path: Path) -> Path | None:
    """The ``.DZG`` beside a ``.DZT`` (any letter case of the suffix), if there is one."""
    for suffix in (".DZG", ".dzg", ".Dzg"):
        candidate = path.with_suffix(suffix)
        if candidate.is_file():
            return candidate
    return None


def _marks(raw: np.ndarray) -> list[int]:
    """Trace indices whose sample 1 (the user-mark word) is not 0; none when all are."""
    if raw.shape[1] < 2:
        return []
    marked = np.flatnonzero(raw[:, 1] != 0)
    return [] if marked.size == raw.shape[0] else [int(i) for i in marked]


def _header_dict(first: np.void, chan: np.void) -> dict[str, object]:
    """The fixed fields as Python numbers and strings, the dates and names decoded."""
    out: dict[str, object] = {}
    for name in HEADER_DTYPE.names or ():
        value = first[name]
        if isinstance(value, bytes):
            out[name] = value.split(b"\x00", 1)[0].decode("latin-1").strip()
        elif isinstance(value, np.floating):
            out[name] = float(value)
        else:
            out[name] = int(value)
    out["rhb_cdt"] = _fat_date(int(first["rhb_cdt"]))
    out["rhb_mdt"] = _fat_date(int(first["rhb_mdt"]))
    out["antenna"] = chan["rh_antname"].split(b"\x00", 1)[0].decode("latin-1").strip()
    system = int(first["rh_version"]) >> 3
    out["system"] = system
    out["system_name"] = SYSTEMS.get(system, "unknown")
    out["gps_capable"] = (int(first["rh_version"]) & 0x7) == 2
    return out


def _fat_date(word: int) -> str | None:
    """ISO date of a DZT ``rfDateByte``: bits sec/2:5 min:6 hour:5 day:5 month:4 year-1980:7."""
    try:
        stamp = dt.datetime(
            (word >> 25) + 1980,
            (word >> 21) & 0xF,
            (word >> 16) & 0x1F,
            (word >> 11) & 0x1F,
            (word >> 5) & 0x3F,
            (word & 0x1F) * 2,
        )
    except ValueError:
        return None
    return stamp.isoformat()


def _antenna_freq_hz(name: str, system: int) -> float | None:
    """Frequency of a GSSI antenna from its code (table, then the name), Hz; None if unknown."""
    for key in (name, name.split("x", 1)[0]):
        if key in ANTENNA_FREQ_MHZ:
            return ANTENNA_FREQ_MHZ[key] * 1e6
    from_name = freq_from_text(name)
    if from_name is not None:
        return from_name
    return _MINI_XT_MHZ * 1e6 if system == _MINI_XT else None
