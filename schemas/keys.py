"""Zenoh key expressions: built here and nowhere else.

``scancloud/v1/<survey>/<cart>/ascans`` carries A-scan frames; the service answers on its
siblings, the survey's events: ``.../errors`` carries the reason each rejected frame was
refused, ``.../stored`` what each committed frame added; ``scancloud/v1/<survey>/analyses``
announces each analysis the service stored.
"""

from __future__ import annotations

from schemas.ids import check_id

ROOT = "scancloud/v1"
ASCANS = "ascans"
ERRORS = "errors"
STORED = "stored"
ANALYSES = "analyses"
ASCAN_SUBSCRIPTION = f"{ROOT}/*/*/{ASCANS}"
ERROR_SUBSCRIPTION = f"{ROOT}/*/*/{ERRORS}"


def ascan_key(survey: str, cart: str) -> str:
    """Key on which ``cart`` publishes the A-scan frames of ``survey``."""
    return f"{ROOT}/{check_id(survey, 'survey')}/{check_id(cart, 'cart')}/{ASCANS}"


def error_key(survey: str, cart: str) -> str:
    """Key on which the ingest publishes why a frame of ``cart`` was rejected."""
    return f"{ROOT}/{check_id(survey, 'survey')}/{check_id(cart, 'cart')}/{ERRORS}"


def stored_key(survey: str, cart: str) -> str:
    """Key on which the ingest announces the frames of ``cart`` it committed."""
    return f"{ROOT}/{check_id(survey, 'survey')}/{check_id(cart, 'cart')}/{STORED}"


def analyses_key(survey: str) -> str:
    """Key on which the service announces each analysis of ``survey`` it stored."""
    return f"{ROOT}/{check_id(survey, 'survey')}/{ANALYSES}"


def survey_event_subscriptions(survey: str) -> tuple[str, str, str]:
    """The key expressions of every event of ``survey`` (never its A-scan frames)."""
    s = check_id(survey, "survey")
    return f"{ROOT}/{s}/*/{STORED}", f"{ROOT}/{s}/*/{ERRORS}", analyses_key(s)


def event_kind(key: str) -> str:
    """``stored``, ``errors`` or ``analyses`` of an event key; ``ValueError`` for others."""
    parts = str(key).split("/")
    if "/".join(parts[:2]) == ROOT and (
        (len(parts) == 5 and parts[4] in (STORED, ERRORS))
        or (len(parts) == 4 and parts[3] == ANALYSES)
    ):
        return parts[-1]
    raise ValueError(f"not a survey event key: {key!r}")


def parse_ascan_key(key: str) -> tuple[str, str]:
    """Survey and cart of an A-scan key; raises ``ValueError`` for any other key."""
    parts = str(key).split("/")
    if len(parts) != 5 or "/".join(parts[:2]) != ROOT or parts[4] != ASCANS:
        raise ValueError(f"not an A-scan key: {key!r}")
    return check_id(parts[2], "survey"), check_id(parts[3], "cart")
