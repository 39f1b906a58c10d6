"""The live 3-D viewer: its page and its static files.

``GET /viewer`` (``?survey=ID`` picks the survey) answers ``service/static/viewer.html``; the
page polls the REST API itself. ``GET /viewer/static/{name}`` answers the page's own files from
``service/static/`` and ``plotly.min.js`` from the installed ``plotly`` package (the
JavaScript comes through PyPI, never a CDN). Any other name is a 404 in the JSON error style.
"""

from __future__ import annotations

import re
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Annotated

from fastapi import APIRouter, Query
from fastapi.responses import FileResponse, HTMLResponse

from schemas.ids import ID_PATTERN
from service.errors import NotFoundError

router = APIRouter(tags=["viewer"])

PLOTLY_JS = "plotly.min.js"
STATIC_DIR = Path(__file__).resolve().parents[1] / "static"
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,99}")  # one file name: no "/", no leading "."
_MEDIA = {".js": "text/javascript", ".css": "text/css", ".html": "text/html"}


@cache
def plotly_js_path() -> Path:
    """``plotly/package_data/plotly.min.js`` of the installed ``plotly`` package.

    Raises
    ------
    NotFoundError
        The package is not installed, or is installed without its bundled plotly.js.
    """
    try:
        path = resources.files("plotly").joinpath("package_data", PLOTLY_JS)
    except ModuleNotFoundError:
        raise NotFoundError("plotly.min.js: the plotly package is not installed") from None
    if not isinstance(path, Path) or not path.is_file():
        raise NotFoundError(f"plotly.min.js is not a file of the plotly package ({path})")
    return path


def static_path(name: str) -> Path:
    """The file served as ``/viewer/static/<name>``; NotFoundError when there is none."""
    if name == PLOTLY_JS:
        return plotly_js_path()
    path = STATIC_DIR / name
    if not _NAME.fullmatch(name) or not path.is_file():
        raise NotFoundError(f"no viewer file {name!r}")
    return path


@router.get("/viewer", response_class=HTMLResponse)
def viewer_page(
    survey: Annotated[
        str | None, Query(pattern=ID_PATTERN, description="the survey shown first")
    ] = None,
) -> FileResponse:
    """The live viewer of a survey's ScanCloud (the page reads ``?survey=`` itself)."""
    return FileResponse(static_path("viewer.html"), media_type="text/html")


@router.get("/viewer/static/{name}", include_in_schema=False)
def viewer_static(name: str) -> FileResponse:
    path = static_path(name)
    headers = {"Cache-Control": "public, max-age=86400"} if name == PLOTLY_JS else None
    return FileResponse(path, media_type=_MEDIA.get(path.suffix), headers=headers)
