"""The one description of a ScanCloud Zenoh session's configuration (as JSON5 text).

Processes turn it into a session with ``zenoh.Config.from_json5(zenoh_config_json5(...))``;
this module does not import zenoh so that the contract stays importable everywhere.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Literal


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
    """
    conf = {
        "mode": mode,
        "scouting": {"multicast": {"enabled": multicast_scouting}},
        "listen": {"endpoints": list(listen)},
        "connect": {"endpoints": list(connect)},
    }
    if tls is not None:
        conf["transport"] = {"link": {"tls": tls.link_config()}}
    return json.dumps(conf)
