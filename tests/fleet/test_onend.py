"""The bridge's end of a run (fleet.onend.EndWatch) over real Zenoh sessions: the coordinator's
finished event, its liveliness token gone for the grace, once per run, nothing before a mission."""

from __future__ import annotations

import threading
import time

from fleet import keys
from fleet.events import Finished
from fleet.onend import EndWatch
from fleet.zconfig import ZenohSettings, loopback_endpoint, open_session


class Sessions:
    def __init__(self) -> None:
        self.endpoint = loopback_endpoint()
        self.coordinator = open_session(ZenohSettings(listen=(self.endpoint,)))
        self.bridge = open_session(ZenohSettings(connect=(self.endpoint,)))
        self.calls: list[tuple[float, str]] = []
        self.called = threading.Event()

    def watching(self, grace_s: float):
        """The coordinator's token declared, the bridge's watch on it (given half a second to see it)."""
        token = self.coordinator.liveliness().declare_token(keys.COORDINATOR)
        watch = EndWatch(self.bridge, self.apply, grace_s=grace_s)
        time.sleep(0.5)
        return token, watch

    def apply(self, why: str) -> None:
        self.calls.append((time.monotonic(), why))
        self.called.set()

    def close(self) -> None:
        self.bridge.close()
        self.coordinator.close()


def test_the_coordinator_gone_for_the_grace_ends_the_run_once():
    s = Sessions()
    try:
        token, watch = s.watching(grace_s=0.5)
        watch.rearm()
        t0 = time.monotonic()
        token.undeclare()
        assert s.called.wait(5.0)
        assert s.calls[0][1] == "coordinator gone" and s.calls[0][0] - t0 >= 0.45
        watch.fire("bridge stopping", wait=True)           # already ended: nothing more
        assert len(s.calls) == 1
        watch.rearm()                                       # a new run's mission
        watch.skip("sent home")
        watch.fire("bridge stopping", wait=True)           # sent home: left alone
        assert len(s.calls) == 1
        watch.close()
    finally:
        s.close()


def test_a_token_back_within_the_grace_ends_nothing_and_a_finished_event_does():
    s = Sessions()
    try:
        token, watch = s.watching(grace_s=1.0)
        s.coordinator.put(keys.EVENTS, Finished(outcome="complete", coverage=1.0, unseen_cells=0,
                                                unreachable_cells=0).to_json())
        time.sleep(0.5)
        assert s.calls == []                                 # no mission yet: nothing to end
        watch.rearm()
        token.undeclare()
        time.sleep(0.3)
        token = s.coordinator.liveliness().declare_token(keys.COORDINATOR)
        time.sleep(1.2)
        assert s.calls == []                                 # back within the grace
        s.coordinator.put(keys.EVENTS, Finished(outcome="aborted", coverage=0.5, unseen_cells=3,
                                                unreachable_cells=0).to_json())
        assert s.called.wait(5.0) and s.calls[0][1] == "run aborted"
        token.undeclare()
        watch.close()
    finally:
        s.close()


def test_run_over_waits_for_a_coordinator_back_within_the_grace_and_its_end():
    """A bridge whose parent is gone (fleet.vehiclebridge.VehicleBridge.parent_gone) waits in run_over:
    a coordinator that restarts within the grace keeps the rover driving; its finished event ends it."""
    s = Sessions()
    try:
        token, watch = s.watching(grace_s=1.5)
        stop = threading.Event()
        assert not watch.in_run()                            # no mission: the bridge stops at once
        watch.rearm()
        assert watch.in_run()
        over = threading.Thread(target=watch.run_over, args=(stop,), daemon=True)
        over.start()
        token.undeclare()                                    # the coordinator killed ...
        time.sleep(0.6)
        token = s.coordinator.liveliness().declare_token(keys.COORDINATOR)   # ... and back (mtusp run --resume)
        time.sleep(1.5)
        assert s.calls == [] and over.is_alive() and watch.in_run()
        s.coordinator.put(keys.EVENTS, Finished(outcome="complete", coverage=1.0, unseen_cells=0,
                                                unreachable_cells=0).to_json())
        over.join(5.0)
        assert not over.is_alive() and [why for _, why in s.calls] == ["run complete"]
        assert not watch.in_run()
        token.undeclare()
        watch.close()
    finally:
        s.close()


def test_run_over_ends_the_run_when_no_coordinator_comes_within_the_grace():
    """No coordinator at all (one that was never seen included): the on-end action after the grace."""
    s = Sessions()
    try:
        watch = EndWatch(s.bridge, s.apply, grace_s=0.8)    # no coordinator token ever
        watch.rearm()
        t0 = time.monotonic()
        watch.run_over(threading.Event())
        assert [why for _, why in s.calls] == ["coordinator gone"] and s.calls[0][0] - t0 >= 0.75
        assert not watch.in_run()
        watch.close()
    finally:
        s.close()


def test_our_own_router_gone_longer_than_the_grace_is_not_the_coordinator_gone():
    """Issue 26: the bridge and the coordinator are clients of one router; the router goes for three
    graces. The bridge sees the coordinator's token go, but its own link went with it: no end
    (its rover drives on). Back, the coordinator's token returns and nothing ends; once the token
    goes while our link is up, the grace counts as before."""
    from fleet.router import RouterProcess
    from fleet.zconfig import free_tcp_port

    endpoint = loopback_endpoint(free_tcp_port())
    client = ZenohSettings(mode="client", connect=(endpoint,), listen=())
    calls, called = [], threading.Event()
    with RouterProcess((endpoint,)) as router:
        coordinator, bridge = open_session(client), open_session(client)
        try:
            token = coordinator.liveliness().declare_token(keys.COORDINATOR)
            watch = EndWatch(bridge, lambda why: (calls.append(why), called.set()), grace_s=0.5, upstream=True)
            time.sleep(0.5)
            watch.rearm()
            router.kill()
            assert not called.wait(1.5), calls     # three graces without our router: nothing ends
            router.start()
            assert not called.wait(3.0), calls     # reconnected (within the retry period), the token back
            token.undeclare()
            assert called.wait(5.0) and calls == ["coordinator gone"]
            watch.close()
        finally:
            bridge.close()
            coordinator.close()


def test_a_lone_bridge_connected_to_the_coordinator_itself_counts_its_link_lost_as_the_coordinator_gone():
    """mtusp run's hub: one bridge connects to the coordinator's own endpoint (upstream, but to a peer,
    no router). The coordinator killed takes the bridge's only link with it: that is the coordinator
    gone, and the grace counts (not a router outage to wait out); run_over returns too."""
    s = Sessions()
    try:
        s.coordinator.liveliness().declare_token(keys.COORDINATOR)
        watch = EndWatch(s.bridge, s.apply, grace_s=0.5, upstream=True)
        time.sleep(0.5)
        watch.rearm()
        stop = threading.Event()
        over = threading.Thread(target=watch.run_over, args=(stop,), daemon=True)
        over.start()
        t0 = time.monotonic()
        s.coordinator.close()                               # as a SIGKILL: token and transport gone
        over.join(10.0)
        stop.set()
        assert not over.is_alive(), "the run never ended for the bridge: its rover would drive on unwatched"
        assert [why for _, why in s.calls] == ["coordinator gone"] and 0.45 <= s.calls[0][0] - t0 < 5.0
        watch.close()
    finally:
        s.bridge.close()
