"""``--web [HOST:]PORT`` for the commands: the argument and starting the view of a flight.

Light on purpose: every ``gcs`` command registers its arguments at start-up, and the server
(aiohttp) is imported only when ``--web`` is given.
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from gcs.web.address import AddressError, WebAddress, WebError, parse_address

if TYPE_CHECKING:
    from gcs.config.mission import MissionConfig
    from gcs.mission.runner import RunOptions
    from gcs.web.hook import LiveWeb

__all__ = ["WebError", "add_web_argument", "open_live_web", "web_address"]


def web_address(text: str) -> WebAddress:
    """The ``--web`` option's type: a bad value is refused at parse time, in one line."""
    try:
        return parse_address(text)
    except AddressError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_web_argument(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument(
        "--web",
        type=web_address,
        metavar="[HOST:]PORT",
        help=f"serve a web view of {what} on 127.0.0.1:PORT (another HOST must be given "
        "explicitly, and its page then needs the token printed at start)",
    )


def open_live_web(
    address: WebAddress | None, mission: MissionConfig, opts: RunOptions, land_all: bool = True
) -> LiveWeb | None:
    """Start the web view at ``address`` (None: no view) and hook it into ``opts``.

    Raises WebError (an address that cannot be listened on) before anything flies.
    """
    if address is None:
        return None
    from gcs.web.hook import LiveWeb

    view = LiveWeb(mission, address, notify=opts.notify, land_all=land_all)
    view.start()
    opts.on_tick = view.on_tick
    opts.on_start = view.on_start
    return view
