"""The one description of a ScanCloud Zenoh session's configuration (as JSON5 text).

Processes turn it into a session with ``zenoh.Config.from_json5(zenoh_config_json5(...))``;
this module does not import zenoh so that the contract stays importable everywhere.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Literal

BLOCK_CLOSE_S = 120.0
"""Seconds a blocked put waits before Zenoh closes the link (see :func:`zenoh_config_json5`)."""
LEASE_S = 60.0
"""Seconds of silence after which a peer gives a session's link up (:func:`zenoh_config_json5`)."""


@dataclass(frozen=True)
class ZenohTls:
    """TLS of a session's ``tls/`` endpoints (PEM file paths).

    Attributes
    ----------
    root_ca_certificate : str
        The CA that signed the other side's certificate.
    certificate, private_key : str or None
        This side's certificate and key: a listener's server certificate, and for mutual TLS
        (the router's ACL names carts by their certificate's common name) the client's.
    """

    root_ca_certificate: str
    certificate: str | None = None
    private_key: str | None = None

    def __post_init__(self) -> None:
        if (self.certificate is None) != (self.private_key is None):
            raise ValueError("a TLS certificate needs its private key, and the key its certificate")

    def link_config(self) -> dict:
        """The ``transport.link.tls`` section of a Zenoh configuration."""
        tls: dict = {"root_ca_certificate": self.root_ca_certificate}
        if self.certificate is not None:
            tls |= {
                "listen_certificate": self.certificate,
                "listen_private_key": self.private_key,
                "connect_certificate": self.certificate,
                "connect_private_key": self.private_key,
                "enable_mtls": True,
            }
        return tls


def zenoh_config_json5(
    listen: list[str] | tuple[str, ...] = (),
    connect: list[str] | tuple[str, ...] = (),
    mode: Literal["peer", "client"] = "peer",
    multicast_scouting: bool = False,
    tls: ZenohTls | None = None,
    block_close_s: float = BLOCK_CLOSE_S,
    lease_s: float = LEASE_S,
) -> str:
    """JSON5 configuration of a Zenoh session.

    Parameters
    ----------
    listen, connect : sequence of str
        Endpoints such as ``tcp/127.0.0.1:7447``. On one machine one side listens and the
        other connects, so no router is needed; at scale both connect to routers.
    mode : {"peer", "client"}
        Zenoh session mode.
    multicast_scouting : bool
        Off by default: discovery goes only through the explicit endpoints.
    tls : ZenohTls, optional
        Certificates of ``tls/`` endpoints (docs/security.md).
    block_close_s : float
        How long a put of a blocking (reliable, non-droppable) message may wait for room in
        the link's queue before Zenoh closes the link. Zenoh's own default is 5 s: an ingest
        that pushes back for longer (a DuckDB checkpoint of a big store) then loses the link,
        and the puts made until it is reopened go nowhere (measured: 1.3 M frames of 1.37 M
        in 40 s with two 8 s stalls). Back-pressure must not turn into loss, so ScanCloud
        waits :data:`BLOCK_CLOSE_S`.
    lease_s : float
        The lease this session announces: a peer that has heard nothing from it for that long
        closes the link. While the ingest pushes back, its side of the link reads nothing, so
        Zenoh's 10 s default closes the link under a stall of 10 s (measured: a 13 s stall lost
        646 of 30,474 frames, without a warning). :data:`LEASE_S` outlasts the ingest's stalls;
        a killed peer is still found at once, as its connection resets.
    """
    conf = {
        "mode": mode,
        "scouting": {"multicast": {"enabled": multicast_scouting}},
        "listen": {"endpoints": list(listen)},
        "connect": {"endpoints": list(connect)},
    }
    link: dict = {
        "tx": {
            "lease": int(lease_s * 1e3),
            "queue": {
                "congestion_control": {"block": {"wait_before_close": int(block_close_s * 1e6)}}
            },
        }
    }
    if tls is not None:
        link["tls"] = tls.link_config()
    conf["transport"] = {"link": link}
    return json.dumps(conf)
