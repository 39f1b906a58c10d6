"""GPS positions of a GSSI recording: the ``.DZG`` file beside a ``.DZT``.

A DZG file is NMEA 0183 text written by the SIR controller: each ``$GSSIS,<scan>,<time>``
line names the scan (trace) being recorded when the fix that follows it arrived, and the next
``$GPGGA`` (or ``$GNGGA``) sentence holds that fix. :func:`read_dzg` reads the (scan, latitude,
longitude, altitude) pairs; :func:`trace_positions_from_fixes` puts every trace on the survey's
plan by linear interpolation between fixes, in metres east and north of the first fix.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

EARTH_RADIUS_M = 6_371_008.8
"""Mean Earth radius (IUGG), m: the local projection's scale."""


class GpsFileError(ValueError):
    """A DZG file that holds no usable fix (the message says what was wrong)."""


@dataclass(frozen=True)
class GpsFixes:
    """GPS fixes tied to scans of a recording.

    Attributes
    ----------
    scan : numpy.ndarray
        int64 (k,), strictly increasing scan (trace) indices.
    lat_deg, lon_deg : numpy.ndarray
        float64 (k,), WGS 84 latitude and longitude, degrees.
    alt_m : numpy.ndarray
        float64 (k,), altitude above mean sea level, m (nan where the sentence lacked it).
    """

    scan: np.ndarray
    lat_deg: np.ndarray
    lon_deg: np.ndarray
    alt_m: np.ndarray


def _nmea_degrees(value: str, hemisphere: str, degree_digits: int) -> float:
    """``ddmm.mmmm`` / ``dddmm.mmmm`` and N/S/E/W to signed decimal degrees."""
    degrees = float(value[:degree_digits]) + float(value[degree_digits:]) / 60.0
    return -degrees if hemisphere in ("S", "W") else degrees


def _checksum_ok(sentence: str) -> bool:
    """An NMEA sentence's ``*hh`` checksum matches (True when it carries none)."""
    body, sep, given = sentence.lstrip("$").partition("*")
    if not sep:
        return True
    acc = 0
    for ch in body:
        acc ^= ord(ch)
    try:
        return acc == int(given[:2], 16)
    except ValueError:
        return False


def read_dzg(path: str | Path) -> GpsFixes:
    """Read the scan-tagged GPS fixes of a DZG file.

    Parameters
    ----------
    path : str or Path
        The ``.DZG`` file.

    Returns
    -------
    GpsFixes
        One fix per ``$GSSIS`` line followed by a valid GGA sentence with a fix (quality > 0);
        sentences with a bad checksum are skipped, as are repeated scan numbers.

    Raises
    ------
    GpsFileError
        If the file holds no scan-tagged fix.
    """
    path = Path(path)
    scans: list[int] = []
    fixes: list[tuple[float, float, float]] = []
    pending: int | None = None
    for raw in path.read_text(errors="replace").splitlines():
        sentence = raw.strip()
        if not sentence.startswith("$") or not _checksum_ok(sentence):
            continue
        fields = sentence.split("*")[0].split(",")
        tag = fields[0][1:]
        if tag == "GSSIS" and len(fields) >= 2:
            try:
                pending = int(fields[1])
            except ValueError:
                pending = None
        elif tag.endswith("GGA") and pending is not None and len(fields) >= 10:
            try:
                quality = int(fields[6] or 0)
                lat = _nmea_degrees(fields[2], fields[3], 2)
                lon = _nmea_degrees(fields[4], fields[5], 3)
            except (ValueError, IndexError):
                pending = None
                continue
            try:
                alt = float(fields[9])
            except ValueError:
                alt = math.nan
            if quality > 0 and (not scans or pending > scans[-1]):
                scans.append(pending)
                fixes.append((lat, lon, alt))
            pending = None
    if not scans:
        raise GpsFileError(f"{path}: no $GSSIS line followed by a GGA fix")
    arr = np.asarray(fixes, np.float64)
    return GpsFixes(np.asarray(scans, np.int64), arr[:, 0], arr[:, 1], arr[:, 2])


def trace_positions_from_fixes(fixes: GpsFixes, n_traces: int) -> tuple[np.ndarray, np.ndarray]:
    """Plan position of every trace, m east and north of the first fix.

    Parameters
    ----------
    fixes : GpsFixes
        Scan-tagged fixes (:func:`read_dzg`).
    n_traces : int
        Traces in the recording.

    Returns
    -------
    x_m, y_m : numpy.ndarray
        float64 (n_traces,): east and north, m. Traces between fixes are interpolated
        linearly in scan number; traces before the first or after the last fix take its
        position.

    Notes
    -----
    A local equirectangular projection about the first fix,
    ``x = R cos(lat_0) (lon - lon_0)``, ``y = R (lat - lat_0)`` (angles in radians): its error
    over a survey of a few kilometres is well below a GPS fix's own.

    Examples
    --------
    >>> f = GpsFixes(np.array([0, 10]), np.array([0.0, 1e-5]), np.array([0.0, 0.0]),
    ...              np.array([0.0, 0.0]))
    >>> x, y = trace_positions_from_fixes(f, 11)
    >>> round(float(y[10]), 3), round(float(y[5]), 3), float(x[10])
    (1.112, 0.556, 0.0)
    """
    lat0, lon0 = math.radians(fixes.lat_deg[0]), math.radians(fixes.lon_deg[0])
    east = EARTH_RADIUS_M * math.cos(lat0) * (np.radians(fixes.lon_deg) - lon0)
    north = EARTH_RADIUS_M * (np.radians(fixes.lat_deg) - lat0)
    scan = np.arange(n_traces, dtype=np.float64)
    return np.interp(scan, fixes.scan, east), np.interp(scan, fixes.scan, north)
