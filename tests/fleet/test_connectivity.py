"""fleet.connectivity: a session that reaches the fleet through a router knows when its own link
goes and comes back; a hub is always online; describe names who it is connected to."""

from __future__ import annotations

import threading
import time

from fleet.connectivity import Connectivity, LinkPeers, describe
from fleet.router import RouterProcess
from fleet.zconfig import ZenohSettings, free_tcp_port, loopback_endpoint, open_session


def test_an_upstream_session_reports_its_router_going_and_coming_back():
    endpoint = loopback_endpoint(free_tcp_port())
    changes, changed = [], threading.Event()

    def on_change(online, now_ns):
        changes.append(online)
        changed.set()

    with RouterProcess((endpoint,)) as router:
        session = open_session(ZenohSettings(mode="client", connect=(endpoint,), listen=()))
        try:
            conn = Connectivity(session, upstream=True, on_change=on_change)
            assert conn.online and conn.check() and changes == []     # connected, no change to report
            peers = describe(session)
            assert len(peers.routers) == 1 and peers.peers == () and peers.any
            router.kill()
            assert changed.wait(15), "the router's going was not reported"
            assert changes[0] is False and not conn.online and not describe(session).any
            changed.clear()
            router.start()
            deadline = time.monotonic() + 20
            while not (changed.wait(0.5) or conn.check()):   # transport events, or the poll, see it return
                assert time.monotonic() < deadline, "the router's return was not seen"
            assert changes[-1] is True and conn.online
            conn.close()
        finally:
            session.close()


def test_a_hub_is_always_online_and_an_empty_link_has_no_one():
    session = open_session(ZenohSettings(listen=(loopback_endpoint(),)))
    try:
        calls = []
        conn = Connectivity(session, upstream=False, on_change=lambda *a: calls.append(a))
        assert conn.check() and conn.online and calls == []        # nobody connected: still online, the hub
        assert describe(session) == LinkPeers(routers=(), peers=())
        conn.close()
    finally:
        session.close()
