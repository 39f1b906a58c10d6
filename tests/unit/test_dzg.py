"""GPS positions from a GSSI DZG file: tiny files with hand-computed positions."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from scancloud.formats.dzg import (
    EARTH_RADIUS_M,
    GpsFileError,
    GpsFixes,
    read_dzg,
    trace_positions_from_fixes,
)


def _nmea(body: str) -> str:
    acc = 0
    for ch in body:
        acc ^= ord(ch)
    return f"${body}*{acc:02X}"


def _gga(lat_deg: float, lon_deg: float, quality: int = 1, alt: str = "12.5") -> str:
    lat_h, lon_h = ("N" if lat_deg >= 0 else "S"), ("E" if lon_deg >= 0 else "W")
    lat, lon = abs(lat_deg), abs(lon_deg)
    lat_s = f"{int(lat):02d}{(lat - int(lat)) * 60:07.4f}"
    lon_s = f"{int(lon):03d}{(lon - int(lon)) * 60:07.4f}"
    return _nmea(f"GPGGA,120000.00,{lat_s},{lat_h},{lon_s},{lon_h},{quality},08,0.9,{alt},M,,M,,")


def _write(tmp_path: Path, lines: list[str]) -> Path:
    path = tmp_path / "FILE____001.DZG"
    path.write_text("\r\n".join(lines) + "\r\n")
    return path


def test_fixes_are_read_with_their_scans_and_signs(tmp_path: Path) -> None:
    path = _write(
        tmp_path,
        [
            _nmea("GSSIS,0,0.000"),
            _gga(45.5, -73.25),
            _nmea("GSSIS,20,0.500"),
            _gga(45.5001, -73.2501, alt=""),
            _nmea("GPRMC,120000.00,A,4530.0000,N,07315.0000,W,0.0,0.0,010120,,,A"),
        ],
    )
    fixes = read_dzg(path)
    assert fixes.scan.tolist() == [0, 20]
    assert fixes.lat_deg == pytest.approx([45.5, 45.5001], abs=1e-7)
    assert fixes.lon_deg == pytest.approx([-73.25, -73.2501], abs=1e-7)
    assert fixes.alt_m[0] == 12.5 and math.isnan(fixes.alt_m[1])


def test_bad_checksums_no_fix_and_repeated_scans_are_skipped(tmp_path: Path) -> None:
    good = _gga(10.0, 20.0)
    corrupt = good[:-2] + ("00" if good[-2:] != "00" else "11")
    path = _write(
        tmp_path,
        [
            _nmea("GSSIS,0,0"),
            corrupt,
            _nmea("GSSIS,5,0"),
            _gga(10.0, 20.0, quality=0),
            _nmea("GSSIS,7,0"),
            good,
            _nmea("GSSIS,7,0"),
            _gga(11.0, 20.0),
        ],
    )
    fixes = read_dzg(path)
    assert fixes.scan.tolist() == [7] and fixes.lat_deg.tolist() == pytest.approx([10.0])


def test_a_file_without_fixes_says_so(tmp_path: Path) -> None:
    path = _write(tmp_path, ["no nmea here", _gga(1.0, 2.0)])  # a fix with no scan tag
    with pytest.raises(GpsFileError, match="no \\$GSSIS line followed by a GGA fix"):
        read_dzg(path)


def test_positions_are_metres_east_and_north_interpolated_between_fixes() -> None:
    lat0 = 60.0
    dlat, dlon = 1e-5, 2e-5
    fixes = GpsFixes(
        np.array([2, 12]),
        np.array([lat0, lat0 + dlat]),
        np.array([5.0, 5.0 + dlon]),
        np.zeros(2),
    )
    x, y = trace_positions_from_fixes(fixes, 15)
    north = EARTH_RADIUS_M * math.radians(dlat)
    east = EARTH_RADIUS_M * math.cos(math.radians(lat0)) * math.radians(dlon)
    assert (x[12], y[12]) == pytest.approx((east, north), rel=1e-6)
    assert (x[7], y[7]) == pytest.approx((east / 2, north / 2), rel=1e-6)  # halfway in scans
    assert (x[0], y[0]) == (0.0, 0.0) and (x[14], y[14]) == pytest.approx((east, north))


def test_a_dzt_with_a_dzg_beside_it_is_placed_by_its_gps(tmp_path: Path) -> None:
    from scancloud.formats import read_recording
    from scancloud.formats.writers import write_dzt

    raw = np.full((21, 64), 32768, np.uint16)
    dzt = write_dzt(tmp_path / "FILE____001.DZT", raw, range_ns=20.0, spm=50.0)
    assert read_recording(dzt).x_m is None  # no DZG yet: the trace spacing places it
    _write(tmp_path, [_nmea("GSSIS,0,0"), _gga(45.0, 7.0), _nmea("GSSIS,20,1"), _gga(45.0001, 7.0)])
    rec = read_recording(dzt)
    assert rec.header["gps_fixes"] == 2 and rec.header["gps_file"].endswith(".DZG")
    north = EARTH_RADIUS_M * math.radians(1e-4)
    assert rec.y_m[20] == pytest.approx(north, rel=1e-6) and rec.y_m[10] == pytest.approx(north / 2)
    assert np.allclose(rec.x_m, 0.0)
    assert read_recording(dzt, gps=False).x_m is None
    (tmp_path / "FILE____001.DZG").write_text("garbage\n")
    with pytest.raises(ValueError, match=r"its GPS file .*no \$GSSIS line"):
        read_recording(dzt)
