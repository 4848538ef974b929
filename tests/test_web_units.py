"""The web view's pure parts: the --web address and its token, the feed, the publisher."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from gcs.web.address import (
    AddressError,
    WebAddress,
    authorised,
    is_loopback,
    parse_address,
    token_for,
)
from gcs.web.feed import Feed, Publisher
from gcs.web.snapshot import nearest_pair, swarm_fields


# -- the address and the token ---------------------------------------------------------------------
@pytest.mark.parametrize(
    ("text", "host", "port"),
    [
        ("8765", "127.0.0.1", 8765),
        ("localhost:8000", "localhost", 8000),
        ("0.0.0.0:8765", "0.0.0.0", 8765),
        ("[::1]:9000", "::1", 9000),
        ("192.168.1.20:0", "192.168.1.20", 0),
    ],
)
def test_address_forms(text: str, host: str, port: int) -> None:
    assert parse_address(text) == WebAddress(host, port)


@pytest.mark.parametrize(
    ("text", "says"),
    [("web", "is no port"), ("70000", "outside"), ("::1:80", "brackets"), (":80", "no host")],
)
def test_bad_addresses_name_the_problem(text: str, says: str) -> None:
    with pytest.raises(AddressError, match=says) as err:
        parse_address(text)
    assert text in str(err.value)


def test_only_loopback_goes_without_a_token() -> None:
    for host in ("127.0.0.1", "127.3.4.5", "::1", "localhost"):
        assert is_loopback(host) and token_for(WebAddress(host, 1)) is None
    # Spelled-out other addresses, and names that could resolve anywhere, need a token.
    for host in ("0.0.0.0", "::", "192.168.1.20", "gcs.lab", "10.0.0.1"):
        tok = token_for(WebAddress(host, 1))
        assert not is_loopback(host) and tok is not None and len(tok) >= 20
    assert token_for(WebAddress("0.0.0.0", 1)) != token_for(WebAddress("0.0.0.0", 1))


@given(st.text(min_size=1, max_size=40), st.one_of(st.none(), st.text(max_size=40)))
@example("secret", "secret")
@example("secret", None)
@example("secret", "")
def test_authorised_only_with_the_exact_token(required: str, given_: str | None) -> None:
    assert authorised(required, given_) == (given_ == required)
    assert authorised(None, given_)


# -- the publisher: bounded, lock-step -------------------------------------------------------------
@given(
    st.lists(st.floats(min_value=0.0, max_value=0.5), min_size=1, max_size=300),
    st.floats(min_value=1.0, max_value=50.0),
)
@example([0.001] * 300, 10.0)
@example([0.0] * 50, 10.0)
def test_publisher_never_exceeds_its_rate(gaps: list[float], rate_hz: float) -> None:
    clock = {"t": 0.0}
    feed = Feed()
    pub = Publisher(feed, rate_hz, now=lambda: clock["t"])
    builds: list[float] = []
    published_at = []
    for gap in gaps:
        clock["t"] += gap
        if pub.offer(lambda: builds.append(clock["t"]) or {"t": clock["t"]}):
            published_at.append(clock["t"])
    # A snapshot is built only when it is published, and publications are a period apart.
    assert builds == published_at and pub.published == len(published_at)
    assert np.all(np.diff(published_at) >= 1.0 / rate_hz - 1e-12)
    duration = clock["t"] - gaps[0]
    assert len(published_at) <= duration * rate_hz + 1 + 1e-9
    # Dense offers are not starved: no gap longer than a period plus one offer spacing.
    if published_at:
        assert feed.read().snapshot == {"t": published_at[-1]}
        spacing = max(gaps[1:], default=0.0)
        assert clock["t"] - published_at[-1] < 1.0 / rate_hz + spacing + 1e-9


def test_publisher_rejects_a_rate_of_zero() -> None:
    with pytest.raises(ValueError, match="rate_hz"):
        Publisher(Feed(), 0.0)


def test_feed_events_keep_order_and_bound() -> None:
    feed = Feed(events_keep=5)
    for i in range(8):
        feed.add_event({"text": f"e{i}"})
    r = feed.read(0)
    assert [e["text"] for e in r.events] == ["e3", "e4", "e5", "e6", "e7"]
    assert [e["id"] for e in r.events] == [4, 5, 6, 7, 8] and r.last_event_id == 8
    assert feed.read(6).events == [{"text": "e6", "id": 7}, {"text": "e7", "id": 8}]
    assert feed.read(8).events == []


def test_a_reader_holding_the_feed_never_sees_a_torn_write() -> None:
    # Writers on one thread, a reader on another: every reading is a whole snapshot.
    feed = Feed()
    stop = threading.Event()
    seen: list[dict[str, int]] = []

    def read() -> None:
        while not stop.is_set():
            snap = feed.read().snapshot
            if snap is not None:
                seen.append(snap)

    reader = threading.Thread(target=read)
    reader.start()
    # write until the reader has read a good many times (a loaded machine may not run it at
    # all during the first thousands of writes), within a generous bound
    deadline = time.monotonic() + 30.0
    i = 0
    while i < 5000 or (len(seen) < 200 and time.monotonic() < deadline):
        feed.put({"a": i, "b": i})
        i += 1
    stop.set()
    reader.join(10)
    assert len(seen) >= 200 and all(s["a"] == s["b"] for s in seen)
    assert feed.read().snapshot == {"a": i - 1, "b": i - 1}


# -- snapshot helpers ------------------------------------------------------------------------------
@given(
    st.lists(st.tuples(*(st.floats(-10, 10) for _ in range(3))), min_size=0, max_size=6),
    st.lists(st.booleans(), min_size=6, max_size=6),
)
def test_nearest_pair_is_the_minimum_over_known_pairs(
    pts: list[tuple[float, float, float]], unknown: list[bool]
) -> None:
    p = np.array(pts, dtype=float).reshape(-1, 3)
    for i in range(len(p)):
        if unknown[i]:
            p[i] = np.nan
    names = [f"v{i}" for i in range(len(p))]
    got = nearest_pair(names, p)
    known = [i for i in range(len(p)) if not unknown[i]]
    dists = [
        float(np.linalg.norm(p[i] - p[j])) for a, i in enumerate(known) for j in known[a + 1 :]
    ]
    if not dists:
        assert got is None
    else:
        assert got is not None and got[2] == pytest.approx(min(dists))
        i, j = names.index(got[0]), names.index(got[1])
        assert float(np.linalg.norm(p[i] - p[j])) == pytest.approx(got[2])


def test_swarm_fields_name_the_decision() -> None:
    f = swarm_fields(2, 5, 0.5, 1.0, np.array([1.0, 2.0, -1.2]))
    assert (f["state"], f["state_name"], f["action"]) == ("S3", "obstacle field", "A6")
    assert f["leader"] == [1.0, 2.0, 1.2]
    none = swarm_fields(-1, -1, 1.0, 1.0, np.full(3, np.nan))
    assert none["state"] is None and none["action"] is None and none["leader"] is None


@given(st.lists(st.floats(0.0, 0.2), min_size=0, max_size=200), st.floats(0.1, 5.0))
@example([], 2.0)
@example([0.0, 0.0], 2.0)
def test_recent_rate_is_the_loop_stats_rate(gaps: list[float], window: float) -> None:
    from gcs.mission.loop_stats import LoopStats
    from gcs.web.snapshot import recent_rate

    stats = LoopStats()
    t = 0.0
    for g in gaps:
        t += g
        stats.tick(t, None, False)
    assert recent_rate(stats.tick_times, window) == pytest.approx(stats.rate(window=window))
