"""Typed client of the ScanCloud REST API (httpx; bodies from ``schemas.api``)."""

from __future__ import annotations

import io
import os
from typing import Any

import httpx
import pyarrow as pa
import pyarrow.parquet as pq

from schemas.api import (
    AnalysisCreate,
    AnalysisPage,
    AnalysisPublic,
    AscanCountPublic,
    AscanMetaPage,
    AscanPublic,
    BscanPublic,
    FrameAccepted,
    PointPage,
    QueryResult,
    RewardIn,
    RewardPage,
    RewardsCreate,
    RewardsStored,
    SurveyCreate,
    SurveyPublic,
    SurveyStats,
)


class ApiError(RuntimeError):
    """An error response of the service, with its status, code and message."""

    def __init__(self, status: int, code: str, message: str) -> None:
        super().__init__(f"HTTP {status} {code}: {message}")
        self.status, self.code, self.message = status, code, message


TOKEN_ENV = "SCANCLOUD_TOKEN"
"""Environment variable of the bearer token a client sends when it is given none."""


def auth_headers(token: str | None) -> dict[str, str]:
    """``Authorization: Bearer`` of ``token``, else of :data:`TOKEN_ENV`; none when neither."""
    token = token if token is not None else os.environ.get(TOKEN_ENV) or None
    return {"Authorization": f"Bearer {token}"} if token else {}


class ScanCloudClient:
    """Blocking client; one instance keeps one connection pool.

    Parameters
    ----------
    base_url : str
        The service, e.g. ``http://127.0.0.1:8000``.
    timeout_s : float
        Per request.
    token : str, optional
        Bearer token of the scopes the caller needs (``service.auth``); default
        ``$SCANCLOUD_TOKEN``. A service in dev mode asks none.

    Examples
    --------
    >>> with ScanCloudClient("http://127.0.0.1:8000") as api:  # doctest: +SKIP
    ...     api.stats("demo").points
    """

    def __init__(self, base_url: str, timeout_s: float = 30.0, token: str | None = None) -> None:
        self.http = httpx.Client(
            base_url=base_url.rstrip("/"), timeout=timeout_s, headers=auth_headers(token)
        )

    def __enter__(self) -> ScanCloudClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self.http.close()

    def _request(self, method: str, url: str, **kw: Any) -> httpx.Response:
        r = self.http.request(method, url, **kw)
        self._raise_for_error(r)
        return r

    @staticmethod
    def _raise_for_error(r: httpx.Response) -> None:
        if r.status_code >= 400:
            try:
                body = r.json()
                raise ApiError(
                    r.status_code, body.get("error", "error"), body.get("message", r.text)
                )
            except ValueError:
                raise ApiError(r.status_code, "error", r.text) from None

    # health
    def health(self) -> dict[str, str]:
        """``GET /healthz``: the process answers (it may not be ready)."""
        return self._request("GET", "/healthz").json()

    def ready(self) -> bool:
        try:
            return self.http.get("/readyz").status_code == 200
        except httpx.TransportError:
            return False

    def metrics(self) -> str:
        return self._request("GET", "/metrics").text

    # surveys
    def create_survey(self, body: SurveyCreate) -> SurveyPublic:
        r = self._request("POST", "/v1/surveys", json=body.model_dump(mode="json"))
        return SurveyPublic.model_validate(r.json())

    def ensure_survey(self, body: SurveyCreate) -> SurveyPublic:
        """Create the survey, or return the stored one when its id exists already."""
        try:
            return self.create_survey(body)
        except ApiError as exc:
            if exc.status != 409:
                raise
            return self.survey(body.id)

    def survey(self, survey_id: str) -> SurveyPublic:
        return SurveyPublic.model_validate(self._request("GET", f"/v1/surveys/{survey_id}").json())

    def surveys(self) -> list[SurveyPublic]:
        items = self._request("GET", "/v1/surveys").json()["items"]
        return [SurveyPublic.model_validate(s) for s in items]

    def stats(self, survey_id: str) -> SurveyStats:
        return SurveyStats.model_validate(
            self._request("GET", f"/v1/surveys/{survey_id}/stats").json()
        )

    # points
    def points(self, survey_id: str, limit: int = 1000, **filters: Any) -> PointPage:
        """One page of points as JSON; pass ``next_cursor`` as ``after=`` for the next."""
        params = {"limit": limit, **{k: v for k, v in filters.items() if v is not None}}
        r = self._request("GET", f"/v1/surveys/{survey_id}/points", params=params)
        return PointPage.model_validate(r.json())

    def points_table(
        self, survey_id: str, limit: int = 1_000_000, fmt: str = "arrow", **filters: Any
    ) -> tuple[pa.Table, int | None]:
        """Points as an Arrow table (sent as Arrow IPC or Parquet) and the next cursor."""
        params = {
            "limit": limit,
            "format": fmt,
            **{k: v for k, v in filters.items() if v is not None},
        }
        r = self._request("GET", f"/v1/surveys/{survey_id}/points", params=params)
        if fmt == "parquet":
            table = pq.read_table(io.BytesIO(r.content))
        else:
            table = pa.ipc.open_stream(r.content).read_all()
        cursor = r.headers.get("X-Next-Cursor") or None
        return table, None if cursor is None else int(cursor)

    def ascan(self, survey_id: str, cart: str, seq: int) -> AscanPublic:
        """One raw A-scan with its samples."""
        r = self._request("GET", f"/v1/surveys/{survey_id}/carts/{cart}/ascans/{seq}")
        return AscanPublic.model_validate(r.json())

    def _bscan(self, survey_id: str, cart: str, seq_from: int, seq_to: int | None, fmt: str):
        params = _params(seq_from=seq_from, seq_to=seq_to, format=fmt)
        return self._request("GET", f"/v1/surveys/{survey_id}/carts/{cart}/bscan", params=params)

    def bscan(
        self, survey_id: str, cart: str, seq_from: int = 0, seq_to: int | None = None
    ) -> BscanPublic:
        """Consecutive raw A-scans of one cart (default: 1024 from ``seq_from``)."""
        r = self._bscan(survey_id, cart, seq_from, seq_to, "json")
        return BscanPublic.model_validate(r.json())

    def bscan_png(
        self, survey_id: str, cart: str, seq_from: int = 0, seq_to: int | None = None
    ) -> bytes:
        """The same radargram as a grey-scale PNG."""
        return self._bscan(survey_id, cart, seq_from, seq_to, "png").content

    def ascans(
        self,
        survey_id: str,
        cart: str | None = None,
        after_seq: int | None = None,
        cursor: str | None = None,
        limit: int = 1000,
    ) -> AscanMetaPage:
        """One page of the A-scan index (no samples) in (cart, seq) order."""
        params = _params(cart=cart, after_seq=after_seq, cursor=cursor, limit=limit)
        r = self._request("GET", f"/v1/surveys/{survey_id}/ascans", params=params)
        return AscanMetaPage.model_validate(r.json())

    # analyses and rewards
    def post_analysis(self, survey_id: str, body: AnalysisCreate) -> AnalysisPublic:
        """Store an analysis (and its rewards); posting the same last_point_id again returns
        the stored one."""
        r = self._request(
            "POST", f"/v1/surveys/{survey_id}/analyses", json=body.model_dump(mode="json")
        )
        return AnalysisPublic.model_validate(r.json())

    def analyses(self, survey_id: str, after_id: int = 0, limit: int = 100) -> AnalysisPage:
        """One page of analyses with id > after_id, in id order."""
        r = self._request(
            "GET",
            f"/v1/surveys/{survey_id}/analyses",
            params={"after_id": after_id, "limit": limit},
        )
        return AnalysisPage.model_validate(r.json())

    def latest_analysis(self, survey_id: str) -> AnalysisPublic | None:
        """The newest analysis of the survey, None when it has none (unknown survey: error)."""
        r = self.http.get(f"/v1/surveys/{survey_id}/analyses/latest")
        if r.status_code == 404:
            self.survey(survey_id)  # raises ApiError when the survey itself does not exist
            return None
        self._raise_for_error(r)
        return AnalysisPublic.model_validate(r.json())

    def post_rewards(self, survey_id: str, rewards: list[RewardIn]) -> RewardsStored:
        """Store rewards once per (cart, step); returns how many were new and duplicates."""
        body = RewardsCreate(rewards=rewards)
        r = self._request(
            "POST", f"/v1/surveys/{survey_id}/rewards", json=body.model_dump(mode="json")
        )
        return RewardsStored.model_validate(r.json())

    def rewards(
        self,
        survey_id: str,
        cart: str | None = None,
        after_step: int | None = None,
        cursor: str | None = None,
        limit: int = 1000,
    ) -> RewardPage:
        """One page of rewards in (cart, step) order."""
        params = _params(cart=cart, after_step=after_step, cursor=cursor, limit=limit)
        r = self._request("GET", f"/v1/surveys/{survey_id}/rewards", params=params)
        return RewardPage.model_validate(r.json())

    # sql
    def query(self, sql: str, limit: int = 10_000) -> QueryResult:
        r = self._request("POST", "/v1/query", json={"sql": sql, "limit": limit})
        return QueryResult.model_validate(r.json())

    def count_ascans(self, survey_id: str, cart: str, first_seq: int, last_seq: int) -> int:
        """A-scans of ``cart`` with seq in ``[first_seq, last_seq]`` the service has committed."""
        r = self._request(
            "GET",
            f"/v1/surveys/{survey_id}/carts/{cart}/stored",
            params={"seq_from": first_seq, "seq_to": last_seq},
        )
        return AscanCountPublic.model_validate(r.json()).stored

    # admin (the admin token)
    def admin_settings(self) -> dict[str, Any]:
        """The service's effective settings, tokens masked."""
        return self._request("GET", "/v1/admin/settings").json()

    def checkpoint(self) -> dict[str, str]:
        """Write the store's WAL into its database file now."""
        return self._request("POST", "/v1/admin/checkpoint").json()

    # ingest over HTTP
    def post_frame(self, payload: bytes) -> FrameAccepted:
        r = self._request(
            "POST",
            "/v1/frames",
            content=payload,
            headers={"content-type": "application/vnd.apache.arrow.stream"},
        )
        return FrameAccepted.model_validate(r.json())


def _params(**values: Any) -> dict[str, Any]:
    """Query parameters without the ones left as None."""
    return {k: v for k, v in values.items() if v is not None}
