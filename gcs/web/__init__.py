"""The live web view (``--web``): a page that shows a flight, or a recorded one, in a browser.

Layers: ``address`` (what to bind, whether a token is needed), ``feed`` (the latest-value slot
the control loop writes and the server reads, and the rate-bounded publisher), ``snapshot``
(what the page shows, built from a running mission), ``replay_frames`` (the same from a flight
folder), ``server`` (aiohttp in its own thread) and ``hook`` (the glue the CLI uses). The page
itself is plain HTML, CSS and JavaScript under ``static/``, shipped as package data.
"""
