"""End to end: the real service and the real simulated cart as processes on loopback."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from clients.rest import ScanCloudClient
from scancloud.scene import default_scene
from tests.conftest import REPO

pytestmark = pytest.mark.e2e


def _simulate(svc, survey: str, timeout_s: float = 180) -> str:
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "cli.main",
            "simulate",
            "--survey",
            survey,
            "--url",
            svc.url,
            "--zenoh-connect",
            svc.zenoh_endpoint,
            "--rate",
            "5000",
            "--line-spacing-m",
            "0.2",
            "--frame-traces",
            "200",
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=timeout_s,
        check=False,
    )
    assert out.returncode == 0, out.stdout + out.stderr + svc.log_tail()
    return out.stdout


def test_streamed_survey_is_queryable_and_persists(service_factory, tmp_path) -> None:
    svc = service_factory(tmp_path / "data")
    printed = _simulate(svc, "e2e")
    sphere = default_scene().objects[0]
    top_m = sphere.centre_m[2] - sphere.radius_m
    with ScanCloudClient(svc.url) as api:
        stats = api.stats("e2e")
        n_sent = int(printed.split("sent ")[1].split(" ")[0])
        assert stats.traces == n_sent > 1000
        assert stats.points > 0
        # REST: the strongest points lie over the sphere, at the depth of its top
        pts = api.points("e2e", limit=100_000).items
        strongest = sorted(pts, key=lambda p: -p.amplitude)[:30]
        assert np.median([p.depth_m for p in strongest]) == pytest.approx(top_m, abs=0.05)
        assert np.median([p.x_m for p in strongest]) == pytest.approx(sphere.centre_m[0], abs=0.2)
        assert np.median([p.y_m for p in strongest]) == pytest.approx(sphere.centre_m[1], abs=0.2)
        # SQL: the same answer through the analytics view
        row = api.query(
            "SELECT median(depth_m) FROM (SELECT depth_m FROM v_points WHERE survey_id = 'e2e' "
            "ORDER BY amplitude DESC LIMIT 30)"
        ).rows[0]
        assert row[0] == pytest.approx(top_m, abs=0.05)
        before = api.query("SELECT count(*), sum(amplitude) FROM points").rows[0]
    svc.stop()
    again = service_factory(tmp_path / "data")
    with ScanCloudClient(again.url) as api:
        assert api.query("SELECT count(*), sum(amplitude) FROM points").rows[0] == before
        assert api.stats("e2e").traces == n_sent
        assert len(api.ascan("e2e", "cart-1", 10).samples) == default_scene().antenna.n_samples
