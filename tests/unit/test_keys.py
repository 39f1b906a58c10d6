"""Tests of schemas.keys and schemas.ids: Zenoh key expressions and safe identifiers."""

from __future__ import annotations

import pytest

from schemas.ids import ID_PATTERN, InvalidIdError, check_id
from schemas.keys import (
    ASCAN_SUBSCRIPTION,
    ERROR_SUBSCRIPTION,
    ROOT,
    ascan_key,
    error_key,
    parse_ascan_key,
)

GOOD_IDS = ["s1", "A", "0", "survey_2024.field-A", "x" * 64, "a.b", "9-9"]
BAD_IDS = [
    "",
    "a/b",
    "/a",
    "a/",
    "*",
    "**",
    "a*",
    "$*",
    "a$b",
    "a b",
    "-a",
    "_a",
    ".a",
    "..",
    "x" * 65,
    "a?b",
    "a#b",
    "é",
    "a\\b",
    "a\tb",
]


@pytest.mark.parametrize("value", GOOD_IDS)
def test_check_id_returns_valid_ids_unchanged(value: str) -> None:
    assert check_id(value, "survey") == value


@pytest.mark.parametrize("value", BAD_IDS)
def test_check_id_refuses_unsafe_ids(value: str) -> None:
    with pytest.raises(InvalidIdError, match="survey id"):
        check_id(value, "survey")


@pytest.mark.parametrize("value", [None, 1, b"s1", ["s1"]])
def test_check_id_refuses_non_strings(value: object) -> None:
    with pytest.raises(InvalidIdError, match="cart id"):
        check_id(value, "cart")  # type: ignore[arg-type]


def test_invalid_id_error_is_a_value_error_naming_the_pattern() -> None:
    with pytest.raises(ValueError, match="must match") as info:
        check_id("a/b", "cart")
    assert ID_PATTERN in str(info.value)
    assert "'a/b'" in str(info.value)


@pytest.mark.parametrize("value", ["s1\n", "c\n"])
def test_check_id_refuses_a_trailing_newline(value: str) -> None:
    with pytest.raises(InvalidIdError):
        check_id(value, "survey")


def test_ascan_and_error_keys_have_the_documented_shape() -> None:
    assert ascan_key("s1", "c1") == "scancloud/v1/s1/c1/ascans"
    assert error_key("s1", "c1") == "scancloud/v1/s1/c1/errors"
    assert ROOT == "scancloud/v1"


@pytest.mark.parametrize("survey", GOOD_IDS)
@pytest.mark.parametrize("cart", ["c1", "cart.2-b"])
def test_parse_ascan_key_inverts_ascan_key(survey: str, cart: str) -> None:
    assert parse_ascan_key(ascan_key(survey, cart)) == (survey, cart)


@pytest.mark.parametrize("bad", ["a/b", "*", "**", "", "$*", "a b"])
def test_keys_refuse_wildcards_and_slashes(bad: str) -> None:
    for build in (ascan_key, error_key):
        with pytest.raises(InvalidIdError, match="survey"):
            build(bad, "c1")
        with pytest.raises(InvalidIdError, match="cart"):
            build("s1", bad)


@pytest.mark.parametrize(
    "key",
    [
        "scancloud/v1/s1/c1/errors",
        "scancloud/v2/s1/c1/ascans",
        "other/v1/s1/c1/ascans",
        "scancloud/v1/s1/ascans",
        "scancloud/v1/s1/c1/x/ascans",
        "scancloud/v1/s1/c1/ascans/",
        "/scancloud/v1/s1/c1/ascans",
        "",
    ],
)
def test_parse_ascan_key_refuses_other_keys(key: str) -> None:
    with pytest.raises(ValueError, match="not an A-scan key"):
        parse_ascan_key(key)


@pytest.mark.parametrize(
    ("key", "what"),
    [
        ("scancloud/v1/*/c1/ascans", "survey"),
        ("scancloud/v1/**/c1/ascans", "survey"),
        ("scancloud/v1/s1/*/ascans", "cart"),
        ("scancloud/v1/s1/$*/ascans", "cart"),
        ("scancloud/v1//c1/ascans", "survey"),
    ],
)
def test_parse_ascan_key_refuses_wildcard_parts(key: str, what: str) -> None:
    with pytest.raises(InvalidIdError, match=what):
        parse_ascan_key(key)


def test_subscriptions_match_one_level_per_id() -> None:
    assert ASCAN_SUBSCRIPTION == "scancloud/v1/*/*/ascans"
    assert ERROR_SUBSCRIPTION == "scancloud/v1/*/*/errors"
    # each id is one chunk, matched by one single-chunk wildcard: same chunk count as a key
    key = ascan_key("s1", "c1")
    assert len(ASCAN_SUBSCRIPTION.split("/")) == len(key.split("/"))
    assert "**" not in ASCAN_SUBSCRIPTION
    for sub, built in ((ASCAN_SUBSCRIPTION, key), (ERROR_SUBSCRIPTION, error_key("s1", "c1"))):
        for pattern, chunk in zip(sub.split("/"), built.split("/"), strict=True):
            assert pattern in {"*", chunk}


def test_subscriptions_include_exactly_their_keys_for_zenoh() -> None:
    zenoh = pytest.importorskip("zenoh")
    ascans, errors = zenoh.KeyExpr(ASCAN_SUBSCRIPTION), zenoh.KeyExpr(ERROR_SUBSCRIPTION)
    for survey, cart in (("s1", "c1"), ("field.2024", "cart-7")):
        assert ascans.includes(zenoh.KeyExpr(ascan_key(survey, cart)))
        assert not ascans.includes(zenoh.KeyExpr(error_key(survey, cart)))
        assert errors.includes(zenoh.KeyExpr(error_key(survey, cart)))
        assert not errors.includes(zenoh.KeyExpr(ascan_key(survey, cart)))
    assert not ascans.includes(zenoh.KeyExpr("scancloud/v1/s1/extra/c1/ascans"))
