"""The one description of a ScanCloud Zenoh session's configuration (as JSON5 text).

Processes turn it into a session with ``zenoh.Config.from_json5(zenoh_config_json5(...))``;
this module does not import zenoh so that the contract stays importable everywhere.
"""

from __future__ import annotations

import json
from typing import Literal


def zenoh_config_json5(
    listen: list[str] | tuple[str, ...] = (),
    connect: list[str] | tuple[str, ...] = (),
    mode: Literal["peer", "client"] = "peer",
    multicast_scouting: bool = False,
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
    """
    conf = {
        "mode": mode,
        "scouting": {"multicast": {"enabled": multicast_scouting}},
        "listen": {"endpoints": list(listen)},
        "connect": {"endpoints": list(connect)},
    }
    return json.dumps(conf)
