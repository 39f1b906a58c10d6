"""`scancloud export` of a real service's survey: Parquet, LAS, LAZ, CSV, B-scan and C-scan PNG,
through the service and from the store file when the service is stopped."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import duckdb
import laspy
import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.csv as pa_csv
import pytest
from PIL import Image
from typer.testing import CliRunner

from cli.main import app
from clients.exports import LAS_EXTRA_DIMS, LAS_SCALE_M, las_metadata
from clients.local_service import LocalService, free_port
from clients.rest import ScanCloudClient
from schemas.api import AnalysisCreate, RoiBox, SurveyCreate
from schemas.frames import encode_frame
from tests.conftest import make_frame

SURVEY = "exp1"
CARTS = {"c1": 0.0, "c2": 0.5, "c3": 1.0, "c4": 1.5}  # cart -> y of its line, m
TRACES, FRAME = 500, 100
N_SAMPLES = 256


@dataclass(frozen=True)
class Served:
    svc: LocalService
    data_dir: Path
    points: pa.Table  # every point, as the service sends it
    box: RoiBox  # RoI of the latest analysis


def _cli(*args: str, expect: int = 0) -> str:
    """``scancloud export <args>`` in this process; its output on one line."""
    result = CliRunner().invoke(app, ["export", *args])
    text = " ".join(result.output.split())
    assert result.exit_code == expect, text + repr(result.exception)
    assert result.exception is None or isinstance(result.exception, SystemExit), text
    return text


def _export(url: str, out: Path, fmt: str, *args: str, expect: int = 0) -> str:
    """Export the survey in ``fmt`` to ``out``."""
    return _cli(
        "--survey", SURVEY, "--format", fmt, "--out", str(out), "--url", url, *args, expect=expect
    )


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Served]:
    tmp = tmp_path_factory.mktemp("exports")
    svc = LocalService(
        tmp / "data", log_path=tmp / "service.log", env={"SCANCLOUD_INGEST_MAX_LATENCY_MS": "20"}
    ).start()
    svc.wait_ready()
    try:
        with ScanCloudClient(svc.url) as api:
            api.create_survey(SurveyCreate(id=SURVEY, x_max_m=10, y_max_m=2))
            for cart, y in CARTS.items():
                for seq0 in range(0, TRACES, FRAME):
                    frame = make_frame(SURVEY, cart, seq0, FRAME, N_SAMPLES, y_m=np.full(FRAME, y))
                    api.post_frame(encode_frame(frame))
            points, cursor = api.points_table(SURVEY, limit=5_000_000)
            assert cursor is None and points.num_rows > 2000
            # the box of the points of c2 and c3 near the reflector, so that points lie on its
            # bounds (as the RoI worker's box is the bounds of its RoI points)
            near = points.filter(
                pc.and_(
                    pc.is_in(points.column("cart"), pa.array(["c2", "c3"])),
                    pc.less(pc.abs(pc.subtract(points["x_m"], 1.0)), 0.3),
                )
            )
            bounds = {
                c: (float(pc.min(near[c]).as_py()), float(pc.max(near[c]).as_py()))
                for c in ("x_m", "y_m", "depth_m")
            }
            box = RoiBox(
                x_min=bounds["x_m"][0],
                x_max=bounds["x_m"][1],
                y_min=bounds["y_m"][0],
                y_max=bounds["y_m"][1],
                depth_min=bounds["depth_m"][0],
                depth_max=bounds["depth_m"][1],
            )
            everything = RoiBox(x_min=-9, x_max=99, y_min=-9, y_max=99, depth_min=0, depth_max=9)
            last = int(pc.max(points["id"]).as_py())
            for last_point_id, roi in ((last - 1, everything), (last, box)):  # the latest wins
                api.post_analysis(
                    SURVEY, AnalysisCreate(last_point_id=last_point_id, n_points=last, roi_box=roi)
                )
        yield Served(svc, tmp / "data", points, box)
    finally:
        svc.stop()


def _expected_roi(points: pa.Table, box: RoiBox) -> np.ndarray:
    x, y = points["x_m"].to_numpy(), points["y_m"].to_numpy()
    d = points["depth_m"].to_numpy().astype(np.float64)
    return (
        (box.x_min <= x)
        & (x <= box.x_max)
        & (box.y_min <= y)
        & (y <= box.y_max)
        & (box.depth_min <= d)
        & (d <= box.depth_max)
    ).astype(np.uint8)


def _check_las(path: Path, served: Served) -> laspy.LasData:
    las = laspy.read(path)
    pts = served.points
    assert las.header.version.minor == 4 and las.header.point_format.id == 6
    assert list(las.header.scales) == [LAS_SCALE_M] * 3
    assert {d for d, *_ in LAS_EXTRA_DIMS} <= set(las.point_format.extra_dimension_names)
    assert las.header.point_count == len(las.points) == pts.num_rows
    order = np.argsort(np.asarray(las["point_id"]))
    assert np.array_equal(np.asarray(las["point_id"])[order], pts["id"].to_numpy())
    tol = LAS_SCALE_M / 2 + 1e-9
    np.testing.assert_allclose(np.asarray(las.x)[order], pts["x_m"].to_numpy(), rtol=0, atol=tol)
    np.testing.assert_allclose(np.asarray(las.y)[order], pts["y_m"].to_numpy(), rtol=0, atol=tol)
    np.testing.assert_allclose(
        np.asarray(las.z)[order], -pts["depth_m"].to_numpy(), rtol=0, atol=tol
    )  # up is up
    assert np.array_equal(np.asarray(las["amplitude"])[order], pts["amplitude"].to_numpy())
    assert np.array_equal(np.asarray(las["twt_ns"])[order], pts["twt_ns"].to_numpy())
    assert np.array_equal(np.asarray(las["seq"])[order], pts["seq"].to_numpy())
    assert np.array_equal(np.asarray(las["polarity"])[order], pts["polarity"].to_numpy())
    roi = np.asarray(las["roi"])[order]
    assert np.array_equal(roi, _expected_roi(pts, served.box))
    assert 0 < roi.sum() < pts.num_rows
    meta = las_metadata(las)
    assert meta["survey"] == SURVEY and meta["roi"]["box"] == served.box.model_dump()
    code_of = meta["cart_codes"]
    assert sorted(code_of) == sorted(CARTS)
    carts = np.array([code_of[c] for c in pts["cart"].to_pylist()])
    assert np.array_equal(np.asarray(las.point_source_id)[order], carts)
    return las


def test_las_and_laz_keep_every_point_and_flag_the_roi(served: Served, tmp_path: Path) -> None:
    text = _export(served.svc.url, tmp_path, "las")
    assert f"wrote {served.points.num_rows:,} points" in text
    las = _check_las(tmp_path / f"{SURVEY}.las", served)
    _export(served.svc.url, tmp_path, "laz")
    laz = _check_las(tmp_path / f"{SURVEY}.laz", served)
    assert laz.header.are_points_compressed
    assert (tmp_path / f"{SURVEY}.laz").stat().st_size < (tmp_path / f"{SURVEY}.las").stat().st_size
    assert np.array_equal(las.points.array, laz.points.array)


def test_parquet_and_csv_keep_every_point(served: Served, tmp_path: Path) -> None:
    n = served.points.num_rows
    _cli("--survey", SURVEY, "--out", str(tmp_path), "--url", served.svc.url)  # parquet default
    got = duckdb.sql(
        "SELECT count(*), count(DISTINCT id), min(survey), max(survey), sum(amplitude) "
        f"FROM read_parquet('{tmp_path}/points/*/*.parquet', hive_partitioning = true)"
    ).fetchall()[0]
    assert got[:4] == (n, n, SURVEY, SURVEY)
    assert got[4] == pytest.approx(pc.sum(served.points["amplitude"]).as_py())
    _export(served.svc.url, tmp_path, "csv")
    table = pa_csv.read_csv(tmp_path / f"{SURVEY}.csv").sort_by("id")
    assert table.column_names == [*served.points.column_names, "roi"]
    for column in ("id", "cart", "seq", "rank", "polarity"):
        assert table[column].to_pylist() == served.points[column].to_pylist(), column
    for column in ("x_m", "y_m", "twt_ns", "depth_m", "amplitude"):
        np.testing.assert_allclose(table[column].to_numpy(), served.points[column].to_numpy())
    assert np.array_equal(table["roi"].to_numpy(), _expected_roi(served.points, served.box))


def test_bscan_and_depth_slice_pngs(served: Served, tmp_path: Path) -> None:
    url = served.svc.url
    text = _export(url, tmp_path, "bscan-png", "--cart", "c2")
    assert f"wrote {TRACES:,} traces" in text
    with Image.open(tmp_path / f"{SURVEY}-c2-bscan.png") as img:
        assert img.size == (TRACES, N_SAMPLES)  # traces across, time down
    _export(
        url, tmp_path / "part", "bscan-png", "--cart", "c2", "--seq-from", "100", "--seq-to", "149"
    )
    with Image.open(tmp_path / "part" / f"{SURVEY}-c2-bscan.png") as img:
        assert img.size == (50, N_SAMPLES)
    window = ("--depth-from-m", "0.3", "--depth-to-m", "0.5", "--cell-m", "0.25")
    _export(url, tmp_path, "cscan-png", *window)
    depth = served.points["depth_m"]
    inside = served.points.filter(pc.and_(pc.greater_equal(depth, 0.3), pc.less(depth, 0.5)))
    x = inside["x_m"].to_numpy()
    x0 = np.floor(x.min() / 0.25) * 0.25
    nx = int(np.floor((x.max() - x0) / 0.25)) + 1
    with Image.open(tmp_path / f"{SURVEY}-cscan-0.3-0.5m.png") as img:
        assert img.mode == "RGBA" and img.size == (nx, 7)  # the lines span y 0..1.5 m
        assert img.text["cell_m"] == "0.25"
        alpha = np.asarray(img)[..., 3]
    # the cart lines are 0.5 m (two cells) apart: rows of cells with points between empty rows
    assert (alpha[::2] == 255).any(axis=1).all() and (alpha[1::2] == 0).all()


def test_offline_export_writes_the_same_las_and_errors_are_clear(
    served: Served, tmp_path: Path
) -> None:
    """Last in the module: it stops the service."""
    url = served.svc.url
    _export(url, tmp_path / "on", "las")
    bad = tmp_path / "bad"
    cases = [
        (("--format", "las", "--survey", "nope"), "survey 'nope' does not exist"),
        (("--format", "tiff"), "unknown format 'tiff'"),
        (("--format", "bscan-png", "--cart", "c9"), "cart 'c9' has no A-scans"),
        (("--format", "bscan-png"), "needs --cart"),
        (("--format", "cscan-png", "--depth-from-m", "1"), "needs --depth-from-m and --depth-to-m"),
        (("--format", "las", "--cell-m", "0.1"), "--cell-m applies to --format cscan-png"),
        (("--format", "bscan-png", "--cart", "c1", "--seq-to", "9000"), "--seq-to must be in ["),
        (("--format", "cscan-png", "--depth-from-m", "9", "--depth-to-m", "10"), "no point with 9"),
    ]
    for args, message in cases:
        survey = () if "--survey" in args else ("--survey", SURVEY)
        text = _cli(*survey, *args, "--out", str(bad), "--url", url, expect=2)
        assert message in text and "Traceback" not in text, text
    served.svc.stop()
    offline = ("--url", f"http://127.0.0.1:{free_port()}", "--data-dir", str(served.data_dir))
    text = _cli("--survey", SURVEY, "--format", "las", "--out", str(tmp_path / "off"), *offline)
    assert "offline" in text
    online, off = (laspy.read(tmp_path / w / f"{SURVEY}.las") for w in ("on", "off"))
    assert np.array_equal(online.points.array, off.points.array)
    assert np.array_equal(online.header.offsets, off.header.offsets)
    assert las_metadata(online) == las_metadata(off)
    _cli(
        "--survey",
        SURVEY,
        "--format",
        "bscan-png",
        "--cart",
        "c1",
        "--out",
        str(tmp_path),
        *offline,
    )
    with Image.open(tmp_path / f"{SURVEY}-c1-bscan.png") as img:
        assert img.size == (TRACES, N_SAMPLES)
    text = _cli("--survey", "nope", *offline, expect=2)
    assert "survey 'nope' does not exist" in text
    text = _cli("--survey", SURVEY, *offline[:2], "--data-dir", str(tmp_path / "none"), expect=2)
    assert "no service answers" in text and "no ScanCloud store" in text
