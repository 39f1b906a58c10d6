"""Writers of ScanCloud point tables (Arrow) to LAS / LAZ, CSV and depth-slice PNG files.

Each writer takes the points as an iterable of Arrow tables with the columns of
``GET /v1/surveys/{id}/points`` (``id, cart, seq, rank, x_m, y_m, twt_ns, depth_m, amplitude,
polarity``) plus the ``roi`` flag of :func:`with_roi`, and writes one file. Write guarantee: the
file at ``path`` is written under a temporary name next to it and renamed over ``path`` once
complete, so ``path`` holds either the whole export or what it held before, never a part.
"""

from __future__ import annotations

import io
import json
import os
from collections.abc import Iterable, Iterator, Mapping
from contextlib import ExitStack, contextmanager
from pathlib import Path
from typing import Any

import laspy
import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.csv as pa_csv
from laspy.vlrs.vlrlist import VLRList
from matplotlib import colormaps
from PIL import Image
from PIL.PngImagePlugin import PngInfo

from scancloud.cscan import DepthSlice
from schemas.api import RoiBox

LAS_SCALE_M = 0.001
"""Resolution of the LAS integer coordinates, m: positions are kept to 0.5 mm."""
LAS_POINT_FORMAT = 6
LAS_VLR_USER_ID = "ScanCloud"
LAS_METADATA_RECORD_ID = 1
MAX_CART_CODES = 65_535  # point_source_id is uint16; 0 is left unused
# (name, numpy type, point column, description <= 32 characters)
LAS_EXTRA_DIMS = (
    ("amplitude", np.float32, "amplitude", "envelope / direct-wave reference"),
    ("twt_ns", np.float32, "twt_ns", "two-way travel time, ns"),
    ("roi", np.uint8, "roi", "1: in the latest analysis RoI"),
    ("point_id", np.int64, "id", "ScanCloud point id"),
    ("seq", np.int64, "seq", "A-scan sequence number"),
    ("rank", np.uint8, "rank", "0: strongest peak of its A-scan"),
    ("polarity", np.int8, "polarity", "reflection sign (-1, 0, +1)"),
)


@contextmanager
def replaced_on_success(path: Path) -> Iterator[Path]:
    """A temporary path next to ``path``, renamed over it when the block ends without error.

    Parameters
    ----------
    path : Path
        The file to write; its folder must exist.

    Yields
    ------
    Path
        Where the block writes (``<name>.partial``); removed when the block raises.
    """
    path = Path(path)
    tmp = path.with_name(path.name + ".partial")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def roi_mask(points: pa.Table, box: RoiBox | None) -> np.ndarray:
    """Which points lie in a RoI box (bounds included; depth positive down).

    Parameters
    ----------
    points : pyarrow.Table
        n rows with ``x_m``, ``y_m`` and ``depth_m``.
    box : RoiBox or None
        The RoI of an analysis; None flags no point.

    Returns
    -------
    numpy.ndarray
        bool (n,). Coordinates are compared as float64, as the RoI worker computed the box.
    """
    if box is None:
        return np.zeros(points.num_rows, bool)
    x, y, d = (points.column(c).to_numpy().astype(np.float64) for c in ("x_m", "y_m", "depth_m"))
    return (
        (x >= box.x_min)
        & (x <= box.x_max)
        & (y >= box.y_min)
        & (y <= box.y_max)
        & (d >= box.depth_min)
        & (d <= box.depth_max)
    )


def with_roi(points: pa.Table, box: RoiBox | None) -> pa.Table:
    """``points`` with a ``roi`` column, uint8: 1 for the points in ``box`` (:func:`roi_mask`)."""
    return points.append_column("roi", pa.array(roi_mask(points, box).astype(np.uint8)))


# --- LAS / LAZ -----------------------------------------------------------------------------


def _las_header(first: pa.Table | None) -> laspy.LasHeader:
    header = laspy.LasHeader(point_format=LAS_POINT_FORMAT, version="1.4")
    header.add_extra_dims(
        [
            laspy.ExtraBytesParams(name, dtype, description)
            for name, dtype, _, description in LAS_EXTRA_DIMS
        ]
    )
    header.global_encoding.wkt = True  # LAS 1.4 wants it for point formats 6-10 (no CRS here)
    header.system_identifier = "ScanCloud GPR survey"
    header.generating_software = "scancloud export"
    header.scales = np.full(3, LAS_SCALE_M)
    if first is None:
        header.offsets = np.zeros(3)
    else:  # whole metres at or below the first page: int32 then spans +-2147 km from them
        low = [
            float(pc.min(first.column("x_m")).as_py()),
            float(pc.min(first.column("y_m")).as_py()),
            -float(pc.max(first.column("depth_m")).as_py()),
        ]
        header.offsets = np.floor(low)
    return header


def _cart_codes(carts: pa.ChunkedArray, codes: dict[str, int]) -> np.ndarray:
    """uint16 code of each cart id, 1, 2, ... in order of first appearance (``codes`` grows)."""
    for cart in pc.unique(carts).to_pylist():
        if cart not in codes:
            if len(codes) == MAX_CART_CODES:
                raise ValueError(f"LAS point_source_id holds at most {MAX_CART_CODES} carts")
            codes[cart] = len(codes) + 1
    index = pc.index_in(carts, value_set=pa.array(list(codes), pa.string()))
    return index.to_numpy().astype(np.uint16) + 1


def _las_record(
    points: pa.Table, header: laspy.LasHeader, codes: dict[str, int]
) -> laspy.ScaleAwarePointRecord:
    rec = laspy.ScaleAwarePointRecord.zeros(points.num_rows, header=header)
    amplitude = points.column("amplitude").to_numpy()
    rec.x = points.column("x_m").to_numpy()
    rec.y = points.column("y_m").to_numpy()
    rec.z = -points.column("depth_m").to_numpy().astype(np.float64)
    rec.intensity = np.round(np.clip(amplitude, 0.0, 1.0) * 65535).astype(np.uint16)
    rec.return_number = np.ones(points.num_rows, np.uint8)
    rec.number_of_returns = np.ones(points.num_rows, np.uint8)
    rec.point_source_id = _cart_codes(points.column("cart"), codes)
    for name, dtype, column, _ in LAS_EXTRA_DIMS:
        rec[name] = points.column(column).to_numpy().astype(dtype)
    return rec


def write_las(
    path: Path,
    pages: Iterable[pa.Table],
    compressed: bool = False,
    metadata: Mapping[str, Any] | None = None,
) -> int:
    """Write points as one LAS 1.4 (or LAZ) file, point format 6, page by page.

    Parameters
    ----------
    path : Path
        The ``.las`` or ``.laz`` file.
    pages : iterable of pyarrow.Table
        Points with the point columns and ``roi`` (:func:`with_roi`).
    compressed : bool
        LAZ (lazrs) instead of LAS.
    metadata : mapping, optional
        JSON-ready values stored with the cart codes in the metadata EVLR.

    Returns
    -------
    int
        Points written.

    Notes
    -----
    Coordinates are metres in the survey frame: ``x = x_m``, ``y = y_m`` and
    ``z = -depth_m`` (up is up: the ground surface is z = 0, reflectors below it are
    negative). Scale :data:`LAS_SCALE_M` on every axis, offsets the whole metres at or below
    the first page. ``intensity`` is the amplitude clipped to [0, 1] times 65535 (for
    viewers); ``point_source_id`` the cart's code; return number and count are 1. Extra
    dimensions (extra bytes VLR): :data:`LAS_EXTRA_DIMS`. An EVLR of user id ``ScanCloud``,
    record 1, holds JSON: ``cart_codes`` (cart id -> point_source_id) and ``metadata``.
    """
    codes: dict[str, int] = {}
    n = 0
    with replaced_on_success(path) as tmp, ExitStack() as stack:
        writer: laspy.LasWriter | None = None
        for table in pages:
            if table.num_rows == 0:
                continue
            if writer is None:
                writer = stack.enter_context(
                    laspy.open(tmp, mode="w", header=_las_header(table), do_compress=compressed)
                )
            writer.write_points(_las_record(table, writer.header, codes))
            n += table.num_rows
        if writer is None:
            writer = stack.enter_context(
                laspy.open(tmp, mode="w", header=_las_header(None), do_compress=compressed)
            )
        body = json.dumps({"cart_codes": codes, **(metadata or {})}, sort_keys=True)
        evlr = laspy.VLR(
            LAS_VLR_USER_ID, LAS_METADATA_RECORD_ID, "ScanCloud export (JSON)", body.encode()
        )
        writer.write_evlrs(VLRList([evlr]))
    return n


def las_metadata(las: laspy.LasData) -> dict[str, Any]:
    """The JSON EVLR :func:`write_las` stored (``{}`` when the file has none)."""
    for vlr in [*(las.header.evlrs or []), *las.header.vlrs]:
        if vlr.user_id == LAS_VLR_USER_ID and vlr.record_id == LAS_METADATA_RECORD_ID:
            return json.loads(vlr.record_data)
    return {}


# --- CSV -----------------------------------------------------------------------------------


def write_csv(path: Path, pages: Iterable[pa.Table]) -> int:
    """Write points as one CSV file with a header row (pyarrow.csv), page by page.

    Parameters
    ----------
    path : Path
        The ``.csv`` file.
    pages : iterable of pyarrow.Table
        Points, all with the schema of the first page (every column is written).

    Returns
    -------
    int
        Rows written (an empty file when ``pages`` yields no table).
    """
    n = 0
    with replaced_on_success(path) as tmp, ExitStack() as stack:
        writer: pa_csv.CSVWriter | None = None
        tmp.touch()
        for table in pages:
            if writer is None:
                writer = stack.enter_context(pa_csv.CSVWriter(str(tmp), table.schema))
            writer.write_table(table)
            n += table.num_rows
    return n


# --- PNG -----------------------------------------------------------------------------------


def cscan_png(depth_slice: DepthSlice, colormap: str = "viridis") -> bytes:
    """A depth slice as an RGBA PNG: one pixel per cell, x to the right, y up.

    Parameters
    ----------
    depth_slice : DepthSlice
        The gridded slice, (nx, ny) cells with nx, ny >= 1.
    colormap : str
        Name of a matplotlib colormap; 0 maps to its first colour, the slice's largest
        amplitude to its last.

    Returns
    -------
    bytes
        PNG of width nx and height ny; cells without a point are transparent. Text chunks
        give the grid (``origin_m``, ``cell_m``), the window and ``amplitude_max``.
    """
    values = depth_slice.amplitude_max.T[::-1]  # (ny, nx), north up
    if values.size == 0:
        raise ValueError("the depth slice has no cell")
    filled = np.isfinite(values)
    top = float(values[filled].max()) if filled.any() else 0.0
    scale = 255.0 / top if top > 0 else 0.0
    lut = np.round(colormaps[colormap](np.linspace(0.0, 1.0, 256)) * 255).astype(np.uint8)
    index = np.clip(np.where(filled, values, 0.0) * scale, 0, 255).astype(np.uint8)
    rgba = lut[index]
    rgba[~filled, 3] = 0
    info = PngInfo()
    text = {
        "origin_m": json.dumps(depth_slice.origin_m),
        "cell_m": repr(depth_slice.cell_m),
        "depth_window_m": json.dumps([depth_slice.depth_from_m, depth_slice.depth_to_m]),
        "amplitude_max": repr(top),
        "colormap": colormap,
        "orientation": "x to the right, y up; one pixel per cell",
    }
    for key, value in text.items():
        info.add_text(key, value)
    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(rgba)).save(buf, format="PNG", pnginfo=info)
    return buf.getvalue()


def write_bytes(path: Path, content: bytes) -> int:
    """Write ``content`` to ``path`` (whole or not at all); returns the bytes written."""
    with replaced_on_success(path) as tmp:
        tmp.write_bytes(content)
    return len(content)
