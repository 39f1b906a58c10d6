"""Zenoh key expressions: built here and nowhere else.

``scancloud/v1/<survey>/<cart>/ascans`` carries A-scan frames; ``.../errors`` carries the
reason each rejected frame was refused.
"""

from __future__ import annotations

from schemas.ids import check_id

ROOT = "scancloud/v1"
ASCANS = "ascans"
ERRORS = "errors"
ASCAN_SUBSCRIPTION = f"{ROOT}/*/*/{ASCANS}"
ERROR_SUBSCRIPTION = f"{ROOT}/*/*/{ERRORS}"


def ascan_key(survey: str, cart: str) -> str:
    """Key on which ``cart`` publishes the A-scan frames of ``survey``."""
    return f"{ROOT}/{check_id(survey, 'survey')}/{check_id(cart, 'cart')}/{ASCANS}"


def error_key(survey: str, cart: str) -> str:
    """Key on which the ingest publishes why a frame of ``cart`` was rejected."""
    return f"{ROOT}/{check_id(survey, 'survey')}/{check_id(cart, 'cart')}/{ERRORS}"


def parse_ascan_key(key: str) -> tuple[str, str]:
    """Survey and cart of an A-scan key; raises ``ValueError`` for any other key."""
    parts = str(key).split("/")
    if len(parts) != 5 or "/".join(parts[:2]) != ROOT or parts[4] != ASCANS:
        raise ValueError(f"not an A-scan key: {key!r}")
    return check_id(parts[2], "survey"), check_id(parts[3], "cart")
