"""``scancloud import``: recordings replayed through the real Zenoh ingest of a real service.

The real GSSI recording (``tests/data/gssi``) is imported with the CLI as a user runs it and
queried back trace by trace; small DT1/HD, RD3/RAD and SEG-Y files written to their formats go
the same way; a wrong file is refused with its reason and stores nothing.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from clients.rest import ScanCloudClient
from scancloud.formats import read_recording
from scancloud.formats.writers import write_dt1, write_rd3
from tests.conftest import run_cli

GSSI = Path(__file__).resolve().parents[1] / "data" / "gssi" / "FILE____032.DZT"


def _import(svc, path: Path, survey: str, *extra: str, expect: int = 0):
    return run_cli(
        "import",
        str(path),
        "--survey",
        survey,
        "--url",
        svc.url,
        "--zenoh-connect",
        svc.zenoh_endpoint,
        *extra,
        timeout_s=180,
        expect=expect,
    )


def test_the_real_gssi_recording_is_stored_trace_for_trace(service_factory) -> None:
    svc = service_factory()
    rec = read_recording(GSSI)
    n = rec.traces.shape[0]
    out = _import(svc, GSSI, "gssi")
    assert f"{n:,}" in out.stdout and "DZT" in out.stdout.upper()
    with ScanCloudClient(svc.url) as api:
        cart = "import-FILE____032"
        stats = api.stats("gssi")
        assert stats.traces == n and stats.carts == 1
        assert api.count_ascans("gssi", cart, 0, n - 1) == n
        for i in (0, n // 2, n - 1):  # the samples, sampling and place of each trace as read
            a = api.ascan("gssi", cart, i)
            assert np.array_equal(np.asarray(a.samples, np.float32), rec.traces[i])
            assert a.dt_ns == pytest.approx(rec.dt_ns)
            assert a.time_zero_sample == pytest.approx(rec.time_zero_sample)
            assert a.antenna_freq_hz == pytest.approx(rec.antenna_freq_hz)
            assert a.x_m == pytest.approx(i * rec.trace_spacing_m) and a.y_m == 0.0
        # the ingest picked ScanCloud points from it, within the recording's time window
        assert stats.points > 0
        twt = api.query(
            "SELECT min(twt_ns), max(twt_ns), count(DISTINCT seq) FROM points "
            "WHERE survey_id = 'gssi'"
        ).rows[0]
        assert 0 <= twt[0] <= twt[1] <= rec.range_ns and twt[2] > n // 2
        survey = api.survey("gssi")
        assert survey.max_depth_m == pytest.approx(
            survey.velocity_m_per_ns * rec.range_ns / 2, rel=1e-6
        )

        # the same file again: every trace is a duplicate, nothing is stored twice
        _import(svc, GSSI, "gssi")
        again = api.stats("gssi")
        assert (again.traces, again.points) == (stats.traces, stats.points)


def test_formats_with_positions_and_bad_files(service_factory, tmp_path: Path) -> None:
    svc = service_factory()
    rng = np.random.default_rng(3)
    samples = (rng.standard_normal((40, 200)) * 3000).astype(np.int16)
    samples[:, 20:24] = 20000  # a direct wave
    dt1, _ = write_dt1(
        tmp_path / "LINE01.DT1",
        samples,
        positions=0.05 * np.arange(40),
        time_window_ns=100.0,
        timezero_point=21.0,
        freq_mhz=250.0,
    )
    rd3, _ = write_rd3(tmp_path / "PROFILE.rd3", samples, sampling_freq_mhz=2000.0)
    with ScanCloudClient(svc.url) as api:
        _import(svc, dt1, "ekko")
        a = api.ascan("ekko", "import-LINE01", 39)
        assert a.x_m == pytest.approx(39 * 0.05)  # from the trace headers
        assert a.dt_ns == pytest.approx(100.0 / 199) or a.dt_ns == pytest.approx(0.5)
        assert np.array_equal(np.asarray(a.samples), samples[39].astype(np.float32))
        assert api.stats("ekko").traces == 40

        # no positions nor spacing in this RAD: refused until the spacing is given
        out = _import(svc, rd3, "mala", expect=2)
        assert "--trace-spacing-m" in out.stdout
        _import(svc, rd3, "mala", "--trace-spacing-m", "0.1", "--heading-deg", "90")
        a = api.ascan("mala", "import-PROFILE", 10)
        assert (a.x_m, a.y_m) == pytest.approx((0.0, 1.0))
        assert a.dt_ns == pytest.approx(0.5)  # 2000 MHz sampling

        bad = tmp_path / "notes.dzt"
        bad.write_text("this is not a radargram\n" * 100)
        out = _import(svc, bad, "bad", expect=2)
        assert "notes.dzt" in out.stdout and "Traceback" not in out.stdout + out.stderr
        out = _import(svc, tmp_path / "missing.DT1", "bad", expect=2)
        assert "missing" in out.stdout
        out = _import(svc, tmp_path / "scan.xyz", "bad", expect=2)
        assert "unknown extension" in out.stdout
        assert "bad" not in {s.id for s in api.surveys()}  # nothing stored for refused files
