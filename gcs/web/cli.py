"""``--web [HOST:]PORT`` for the commands: the argument and starting the view of a flight.

Light on purpose: every ``gcs`` command registers its arguments at start-up, and the server
(aiohttp) is imported only when ``--web`` is given.
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from gcs.web.address import WebError, parse_address

if TYPE_CHECKING:
    from gcs.config.mission import MissionConfig
    from gcs.mission.runner import RunOptions
    from gcs.web.hook import LiveWeb

__all__ = ["WebError", "add_web_argument", "open_live_web"]


def add_web_argument(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument(
        "--web",
        metavar="[HOST:]PORT",
        help=f"serve a web view of {what} on 127.0.0.1:PORT (another HOST must be given "
        "explicitly, and its page then needs the token printed at start)",
    )


def open_live_web(
    spec: str | None, mission: MissionConfig, opts: RunOptions, land_all: bool = True
) -> LiveWeb | None:
    """Start the web view of ``--web spec`` (None: no view) and hook it into ``opts``.

    Raises WebError (a bad address, or one that cannot be listened on) before anything flies.
    """
    if spec is None:
        return None
    address = parse_address(spec)
    from gcs.web.hook import LiveWeb

    view = LiveWeb(mission, address, notify=opts.notify, land_all=land_all)
    view.start()
    opts.on_tick = view.on_tick
    return view
