"""The event bus: every event, in order, to every subscriber; history kept."""

import threading

import pytest

from fleet.bus import EventBus
from fleet.events import VehicleLost, Waiting


def test_subscribers_get_every_event_in_order_and_can_unsubscribe():
    bus = EventBus()
    a, b = [], []
    bus.subscribe(a.append)
    stop_b = bus.subscribe(b.append)
    first = Waiting(vehicles=("ugv1",))
    second = VehicleLost(vehicle="ugv1", cause="silence")
    bus.publish(first)
    stop_b()
    bus.publish(second)
    assert a == [first, second] and b == [first]
    assert bus.history == (first, second)
    stop_b()  # a second unsubscribe does nothing


def test_subscribers_are_called_in_the_order_they_subscribed():
    bus = EventBus()
    calls = []
    for name in ("link", "recorder", "app"):
        bus.subscribe(lambda ev, name=name: calls.append(name))
    bus.publish(Waiting(vehicles=()))
    assert calls == ["link", "recorder", "app"]


def test_a_failing_subscriber_is_not_hidden():
    bus = EventBus()

    def broken(ev):
        raise RuntimeError("printer broke")
    bus.subscribe(broken)
    with pytest.raises(RuntimeError, match="printer broke"):
        bus.publish(Waiting(vehicles=()))


def test_publishing_from_several_threads_loses_nothing():
    bus = EventBus()
    got = []
    lock = threading.Lock()

    def keep(ev):
        with lock:
            got.append(ev)
    bus.subscribe(keep)
    threads = [threading.Thread(target=lambda: [bus.publish(Waiting(vehicles=())) for _ in range(200)])
               for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(got) == len(bus.history) == 800
