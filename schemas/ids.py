"""Identifiers of surveys and carts: short, URL- and key-safe names."""

from __future__ import annotations

import re

ID_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$"
_ID_RE = re.compile(ID_PATTERN.removeprefix("^").removesuffix("$"))


class InvalidIdError(ValueError):
    """An identifier that is not a safe survey or cart name."""


def check_id(value: str, what: str) -> str:
    """Return ``value`` if it is a valid identifier, else raise :class:`InvalidIdError`.

    Valid: 1-64 characters of letters, digits, ``_ . -``, starting with a letter or digit;
    so no ``/``, ``*`` or ``$`` can change the meaning of a Zenoh key or a file path.
    """
    if not isinstance(value, str) or not _ID_RE.fullmatch(value):
        raise InvalidIdError(f"{what} id {value!r} must match {ID_PATTERN}")
    return value
