"""Encoding Arrow results as JSON, Arrow IPC, Parquet or CSV responses."""

from __future__ import annotations

import io
import json

import pyarrow as pa
import pyarrow.csv as pa_csv
import pyarrow.parquet as pq
from fastapi import Response

from schemas.api import PointFormat

MEDIA = {
    PointFormat.JSON: "application/json",
    PointFormat.ARROW: "application/vnd.apache.arrow.stream",
    PointFormat.PARQUET: "application/vnd.apache.parquet",
    PointFormat.CSV: "text/csv",
}


def arrow_bytes(table: pa.Table) -> bytes:
    sink = pa.BufferOutputStream()
    with pa.ipc.new_stream(sink, table.schema) as writer:
        writer.write_table(table)
    return sink.getvalue().to_pybytes()


def table_response(
    table: pa.Table, fmt: PointFormat, json_body: dict, headers: dict[str, str]
) -> Response:
    """``json_body`` is sent for JSON (with the rows under "items"); the table otherwise."""
    if fmt is PointFormat.JSON:
        body = {"items": table.to_pylist(), **json_body}
        return Response(json.dumps(body, default=str), media_type=MEDIA[fmt], headers=headers)
    if fmt is PointFormat.ARROW:
        content = arrow_bytes(table)
    elif fmt is PointFormat.PARQUET:
        buf = io.BytesIO()
        pq.write_table(table, buf)
        content = buf.getvalue()
    else:
        buf = io.BytesIO()
        pa_csv.write_csv(table, buf)
        content = buf.getvalue()
    return Response(content, media_type=MEDIA[fmt], headers=headers)
