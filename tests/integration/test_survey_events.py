"""The survey's events over Zenoh, from a real service, followed by the streaming client."""

from __future__ import annotations

from clients.rest import ScanCloudClient
from clients.stream import CartPublisher, SurveyEvents, open_session
from schemas.api import (
    AnalysisCreate,
    AnalysisStoredMsg,
    FrameRejectedMsg,
    FramesStoredMsg,
    SurveyCreate,
)


def _drain(events: SurveyEvents, want: int) -> list:
    got = []
    while len(got) < want:
        event = events.get(timeout_s=10)
        assert event is not None, f"only {len(got)} of {want} events: {got}"
        got.append(event)
    return got


def test_stored_frames_rejections_and_analyses_are_announced(
    service_factory, frame_factory
) -> None:
    svc = service_factory()
    with ScanCloudClient(svc.url) as api:
        api.create_survey(SurveyCreate(id="s1"))
        api.create_survey(SurveyCreate(id="other"))
        session = open_session(connect=[svc.zenoh_endpoint])
        try:
            with SurveyEvents(session, "s1") as events, SurveyEvents(session, "other") as quiet:
                pub = CartPublisher(session, "s1", "c1")
                assert pub.wait_for_subscriber()
                for i in range(5):
                    pub.publish(frame_factory(seq0=i * 10, n=10))
                assert events.wait_stored("c1", 50, timeout_s=30)
                stored = [e for e in _drain(events, 5) if isinstance(e, FramesStoredMsg)]
                assert sorted((e.first_seq, e.last_seq) for e in stored) == [
                    (i * 10, i * 10 + 9) for i in range(5)
                ]
                assert sum(e.stored for e in stored) == 50
                assert all(e.duplicates == 0 for e in stored)
                # what an event says is stored, the REST API already serves
                assert api.count_ascans("s1", "c1", 0, 49) == 50
                assert sum(e.points for e in stored) == api.stats("s1").points

                pub.publish(frame_factory(seq0=0, n=10))  # again: announced as duplicates
                (dup,) = _drain(events, 1)
                assert isinstance(dup, FramesStoredMsg)
                assert (dup.stored, dup.duplicates) == (0, 10)

                bad = CartPublisher(session, "s1", "c2")
                bad.publish_payload(b"not an arrow stream", 0)
                (rejected,) = _drain(events, 1)
                assert isinstance(rejected, FrameRejectedMsg)
                assert rejected.cart == "c2" and rejected.reason == "malformed"
                assert events.rejections == [rejected]

                last = int(
                    api.query("SELECT max(id) FROM points WHERE survey_id = 's1'").rows[0][0]
                )
                posted = api.post_analysis(
                    "s1", AnalysisCreate(last_point_id=last, n_points=10, label="pipe", r_sc=0.8)
                )
                (analysis,) = _drain(events, 1)
                assert isinstance(analysis, AnalysisStoredMsg)
                assert (analysis.id, analysis.label, analysis.r_sc) == (posted.id, "pipe", 0.8)
                # the same analysis again stores nothing, and announces nothing
                api.post_analysis(
                    "s1", AnalysisCreate(last_point_id=last, n_points=10, label="pipe", r_sc=0.8)
                )
                assert events.get(timeout_s=1.0) is None
                assert quiet.get(timeout_s=0.1) is None  # another survey's events stay apart
        finally:
            session.close()
