"""Export of a survey's ScanCloud: Parquet, LAS / LAZ, CSV, B-scan and depth-slice PNG.

Every export reads through the service when it answers at ``url`` and from the DuckDB file
under ``data_dir``, opened read-only, otherwise; both give the same files. The writers live
in :mod:`clients.exports`; this module picks the source, checks the options and names the
files under ``out``:

- ``parquet``: ``out/points/survey=<id>/part-NNNNN.parquet`` (hive-partitioned);
- ``las`` / ``laz``: ``out/<id>.las`` / ``.laz``; ``csv``: ``out/<id>.csv``;
- ``bscan-png``: ``out/<id>-<cart>-bscan.png``;
- ``cscan-png``: ``out/<id>-cscan-<from>-<to>m.png``.

The ``roi`` flag of LAS / LAZ / CSV is 1 for the points inside the RoI box of the survey's
latest analysis (bounds included), 0 for all when it has none: the store keeps the box, not
the ids of the points the worker found in it.
"""

from __future__ import annotations

import io
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from enum import StrEnum
from pathlib import Path
from typing import Protocol

import duckdb
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from PIL import Image

from cli.offline import open_read_only
from clients.exports import cscan_png, with_roi, write_bytes, write_csv, write_las
from clients.rest import ApiError, ScanCloudClient
from scancloud.cscan import depth_slice
from schemas.api import AnalysisPublic, SurveyPublic
from service.api.images import bscan_png
from service.errors import NotFoundError, ServiceError
from service.settings import ServiceSettings
from service.store import analyses, queries
from service.store.queries import MAX_BSCAN_TRACES, POINT_COLUMNS, PointFilter

PAGE_POINTS = 1_000_000
DEFAULT_CELL_M = 0.1
# columns a store file last opened by an older service lacks, and the value its migration gives
_ADDED_LATER = {"polarity": "0::TINYINT"}  # migration 0003


class ExportFormat(StrEnum):
    PARQUET = "parquet"
    LAS = "las"
    LAZ = "laz"
    CSV = "csv"
    BSCAN_PNG = "bscan-png"
    CSCAN_PNG = "cscan-png"


class ExportError(RuntimeError):
    """An export that cannot be done, said in words (the CLI prints it, no traceback)."""


@dataclass(frozen=True)
class ExportOptions:
    """Options of the image exports; None: not given.

    Attributes
    ----------
    cart : str, optional
        The cart whose line of traces the B-scan draws (``bscan-png``, required).
    seq_from, seq_to : int, optional
        A-scan seq range of the B-scan, inclusive; by default from the cart's first A-scan,
        at most ``MAX_BSCAN_TRACES`` traces.
    depth_from_m, depth_to_m : float, optional
        Depth window of the depth slice, ``[from, to)``, m (``cscan-png``, required).
    cell_m : float, optional
        Side of a depth-slice cell, m (``cscan-png``; ``DEFAULT_CELL_M`` when None).
    """

    cart: str | None = None
    seq_from: int | None = None
    seq_to: int | None = None
    depth_from_m: float | None = None
    depth_to_m: float | None = None
    cell_m: float | None = None


# the formats each option applies to; giving it with another format is an error
_APPLIES_TO = {
    "cart": (ExportFormat.BSCAN_PNG,),
    "seq_from": (ExportFormat.BSCAN_PNG,),
    "seq_to": (ExportFormat.BSCAN_PNG,),
    "depth_from_m": (ExportFormat.CSCAN_PNG,),
    "depth_to_m": (ExportFormat.CSCAN_PNG,),
    "cell_m": (ExportFormat.CSCAN_PNG,),
}


@dataclass(frozen=True)
class Exported:
    """What an export wrote: the file (or partition folder), how many of what, and whence."""

    path: Path
    count: int
    unit: str
    offline: bool
    note: str = ""


# --- sources: the service, or the file read-only -------------------------------------------


class _Source(Protocol):
    offline: bool

    def survey(self, survey: str) -> SurveyPublic: ...
    def pages(self, survey: str, flt: PointFilter) -> Iterator[pa.Table]: ...
    def latest_analysis(self, survey: str) -> AnalysisPublic | None: ...
    def next_seq(self, survey: str, cart: str, after_seq: int | None) -> int | None: ...
    def bscan_png(self, survey: str, cart: str, seq_from: int, seq_to: int) -> bytes: ...


class _Online:
    offline = False

    def __init__(self, api: ScanCloudClient) -> None:
        self.api = api

    def survey(self, survey: str) -> SurveyPublic:
        return self.api.survey(survey)

    def pages(self, survey: str, flt: PointFilter) -> Iterator[pa.Table]:
        filters = {k: v for k, v in asdict(flt).items() if k != "after"}
        after = flt.after
        while True:
            table, after = self.api.points_table(survey, limit=PAGE_POINTS, after=after, **filters)
            yield table
            if after is None:
                return

    def latest_analysis(self, survey: str) -> AnalysisPublic | None:
        return self.api.latest_analysis(survey)

    def next_seq(self, survey: str, cart: str, after_seq: int | None) -> int | None:
        items = self.api.ascans(survey, cart=cart, after_seq=after_seq, limit=1).items
        return items[0].seq if items else None

    def bscan_png(self, survey: str, cart: str, seq_from: int, seq_to: int) -> bytes:
        return self.api.bscan_png(survey, cart, seq_from, seq_to)


class _Offline:
    offline = True

    def __init__(self, con: duckdb.DuckDBPyConnection, raw_dir: Path) -> None:
        self.con, self.raw_dir = con, raw_dir

    def survey(self, survey: str) -> SurveyPublic:
        return SurveyPublic.model_validate(queries.get_survey(self.con, survey))

    def pages(self, survey: str, flt: PointFilter) -> Iterator[pa.Table]:
        where, params = flt.where(survey)
        reader = self.con.sql(
            f"SELECT {_offline_columns(self.con)} FROM points WHERE {where} ORDER BY id",
            params=params,
        ).to_arrow_reader(batch_size=PAGE_POINTS)
        empty = True
        for batch in reader:
            empty = False
            yield pa.Table.from_batches([batch])
        if empty:  # the schema still reaches the writers
            yield reader.schema.empty_table()

    def latest_analysis(self, survey: str) -> AnalysisPublic | None:
        found = analyses.latest_analysis(self.con, survey)
        return None if found is None else AnalysisPublic.model_validate(found)

    def next_seq(self, survey: str, cart: str, after_seq: int | None) -> int | None:
        items, _ = analyses.list_ascans(self.con, survey, cart, after_seq, None, 1)
        return items[0]["seq"] if items else None

    def bscan_png(self, survey: str, cart: str, seq_from: int, seq_to: int) -> bytes:
        loc = queries.ascan_locations(self.con, survey, cart, seq_from, seq_to)
        if loc.num_rows == 0:
            raise NotFoundError(
                f"no A-scans {seq_from}..{seq_to} of cart {cart!r} in survey {survey!r}"
            )
        return bscan_png(queries.read_samples(self.raw_dir, loc))


def _offline_columns(con: duckdb.DuckDBPyConnection) -> str:
    """POINT_COLUMNS as the file has them (read-only: it is not migrated here)."""
    have = {
        r[0]
        for r in con.execute(
            "SELECT column_name FROM information_schema.columns WHERE table_name = 'points'"
        ).fetchall()
    }
    return ", ".join(
        f"{_ADDED_LATER[c]} AS {c}" if c not in have and c in _ADDED_LATER else c
        for c in POINT_COLUMNS
    )


@contextmanager
def _open_source(url: str, data_dir: Path) -> Iterator[_Source]:
    """The service at ``url`` when it is ready, else the store under ``data_dir`` read-only."""
    with ScanCloudClient(url) as api:
        if api.ready():
            yield _Online(api)
            return
    settings = ServiceSettings(data_dir=data_dir)
    try:
        con = open_read_only(data_dir)
    except FileNotFoundError as exc:
        raise ExportError(f"no service answers at {url}, and {exc}") from None
    try:
        yield _Offline(con, settings.raw_dir)
    finally:
        con.close()


# --- the exports ---------------------------------------------------------------------------


def _write_parquet(source: _Source, survey: str, out: Path) -> tuple[Path, int]:
    folder = Path(out) / "points" / f"survey={survey}"
    folder.mkdir(parents=True, exist_ok=True)
    for old in folder.glob("part-*.parquet"):
        old.unlink()
    rows = 0
    for i, table in enumerate(source.pages(survey, PointFilter())):
        if table.num_rows:
            pq.write_table(table, folder / f"part-{i:05d}.parquet")
            rows += table.num_rows
    return folder, rows


def export_parquet(survey: str, out: Path, url: str, data_dir: Path) -> tuple[Path, int]:
    """Write ``out/points/survey=<survey>/part-NNNNN.parquet``; through the service if it runs.

    Returns the partition folder and the number of points written.
    """
    with _open_source(url, data_dir) as source:
        return _write_parquet(source, survey, out)


def _roi_metadata(found: AnalysisPublic | None) -> dict:
    box = None if found is None else found.roi_box
    return {
        "analysis_id": None if found is None else found.id,
        "box": None if box is None else box.model_dump(),
        "rule": "roi = 1 for points with x, y and depth inside box, bounds included",
    }


def _export_points(source: _Source, record: SurveyPublic, out: Path, fmt: ExportFormat) -> Exported:
    survey = record.id
    if fmt is ExportFormat.PARQUET:
        folder, rows = _write_parquet(source, survey, out)
        return Exported(folder, rows, "points", source.offline)
    found = source.latest_analysis(survey)
    box = None if found is None else found.roi_box
    pages = (with_roi(t, box) for t in source.pages(survey, PointFilter()))
    path = out / f"{survey}.{fmt.value}"
    if fmt is ExportFormat.CSV:
        rows = write_csv(path, pages)
    else:
        metadata = {
            "survey": survey,
            "velocity_m_per_ns": record.velocity_m_per_ns,
            "crs": "the survey's local frame, m (no CRS)",
            "z": "z = -depth_m: metres up from the ground surface (up is up)",
            "intensity": "amplitude clipped to [0, 1] times 65535",
            "point_source_id": "cart code, see cart_codes",
            "roi": _roi_metadata(found),
        }
        rows = write_las(path, pages, compressed=fmt is ExportFormat.LAZ, metadata=metadata)
    note = "" if box is not None else "no analysis RoI yet: roi is 0 for every point"
    return Exported(path, rows, "points", source.offline, note)


def _export_bscan(
    source: _Source, survey: str, out: Path, cart: str, seq_from: int | None, seq_to: int | None
) -> Exported:
    asked_to = seq_to
    if seq_from is None:
        seq_from = source.next_seq(survey, cart, None)
        if seq_from is None:
            raise ExportError(f"cart {cart!r} has no A-scans in survey {survey!r}")
    if seq_to is None:
        seq_to = seq_from + MAX_BSCAN_TRACES - 1
    if not 0 <= seq_to - seq_from < MAX_BSCAN_TRACES:
        raise ExportError(f"--seq-to must be in [seq-from, seq-from + {MAX_BSCAN_TRACES - 1}]")
    png = source.bscan_png(survey, cart, seq_from, seq_to)
    path = out / f"{survey}-{cart}-bscan.png"
    write_bytes(path, png)
    n_traces, n_samples = Image.open(io.BytesIO(png)).size
    more = asked_to is None and source.next_seq(survey, cart, seq_to) is not None
    note = f"{n_samples} samples per trace"
    if more:
        note += f"; the cart has A-scans after seq {seq_to}: export them with --seq-from"
    return Exported(path, n_traces, "traces", source.offline, note)


def _export_cscan(
    source: _Source, survey: str, out: Path, d0: float, d1: float, cell_m: float
) -> Exported:
    cols: dict[str, list[np.ndarray]] = {c: [] for c in ("x_m", "y_m", "depth_m", "amplitude")}
    for table in source.pages(survey, PointFilter(depth_min_m=d0, depth_max_m=d1)):
        for c, parts in cols.items():
            parts.append(table.column(c).to_numpy())
    x, y, depth, amp = (np.concatenate(parts) for parts in cols.values())
    grid = depth_slice(x, y, depth, amp, d0, d1, cell_m)
    if grid.n_points == 0:
        raise ExportError(f"survey {survey!r} has no point with {d0:g} <= depth_m < {d1:g}")
    path = out / f"{survey}-cscan-{d0:g}-{d1:g}m.png"
    write_bytes(path, cscan_png(grid))
    nx, ny = grid.amplitude_max.shape
    x0, y0 = grid.origin_m
    note = f"{nx} x {ny} cells of {cell_m:g} m from x {x0:g} m, y {y0:g} m"
    return Exported(path, grid.n_points, "points", source.offline, note)


def _check_options(fmt: ExportFormat, opts: ExportOptions) -> None:
    for name, formats in _APPLIES_TO.items():
        if getattr(opts, name) is not None and fmt not in formats:
            flag = "--" + name.replace("_", "-")
            raise ExportError(f"{flag} applies to --format {' | '.join(formats)}, not {fmt}")
    if fmt is ExportFormat.BSCAN_PNG and opts.cart is None:
        raise ExportError("--format bscan-png needs --cart (the cart whose traces it draws)")
    if fmt is ExportFormat.CSCAN_PNG:
        if opts.depth_from_m is None or opts.depth_to_m is None:
            raise ExportError("--format cscan-png needs --depth-from-m and --depth-to-m")
        if not opts.depth_to_m > opts.depth_from_m:
            raise ExportError("--depth-to-m must be greater than --depth-from-m")
        if opts.cell_m is not None and not opts.cell_m > 0:
            raise ExportError("--cell-m must be > 0")
    if (opts.seq_from or 0) < 0 or (opts.seq_to or 0) < 0:
        raise ExportError("--seq-from and --seq-to must be >= 0")


def export_survey(
    survey: str,
    fmt: ExportFormat | str,
    out: Path,
    url: str,
    data_dir: Path,
    opts: ExportOptions | None = None,
) -> Exported:
    """Export a survey in one format under ``out`` (see the module docstring for the files).

    Parameters
    ----------
    survey : str
        Survey id.
    fmt : ExportFormat
        What to write.
    out : Path
        Output folder (created).
    url : str
        Base URL of the service; when it does not answer, the store is read from
        ``data_dir`` read-only.
    data_dir : Path
        Folder of the store file.
    opts : ExportOptions, optional
        Options of the image formats.

    Returns
    -------
    Exported
        The path written and what it holds.

    Raises
    ------
    ExportError
        Unknown survey or cart, options that do not fit the format, no service and no
        store; the message says which.
    """
    try:
        fmt = ExportFormat(fmt)
    except ValueError:
        known = " | ".join(f.value for f in ExportFormat)
        raise ExportError(f"unknown format {fmt!r}; supported: {known}") from None
    o = opts or ExportOptions()
    _check_options(fmt, o)
    out = Path(out)
    try:
        with _open_source(url, data_dir) as source:
            record = source.survey(survey)
            out.mkdir(parents=True, exist_ok=True)
            if fmt is ExportFormat.BSCAN_PNG:
                return _export_bscan(source, survey, out, str(o.cart), o.seq_from, o.seq_to)
            if fmt is ExportFormat.CSCAN_PNG:
                cell_m = DEFAULT_CELL_M if o.cell_m is None else o.cell_m
                d0, d1 = float(o.depth_from_m or 0.0), float(o.depth_to_m or 0.0)
                return _export_cscan(source, survey, out, d0, d1, cell_m)
            return _export_points(source, record, out, fmt)
    except (ApiError, ServiceError) as exc:
        raise ExportError(exc.message) from None
