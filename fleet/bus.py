"""The coordinator's event bus: every event, in order, to every subscriber.

The coordinator publishes typed events (:mod:`fleet.events`); subscribers are called in
the order they subscribed, on the publishing thread (the coordinator's loop). The Zenoh
publisher and the run recorder subscribe when the coordinator opens; the application
(a printer, the demo's fault injection, a test) subscribes with :meth:`EventBus.subscribe`.
"""

from __future__ import annotations

import logging
import threading
from typing import Callable, Generic, TypeVar

from fleet.events import FleetEvent

log = logging.getLogger(__name__)

Subscriber = Callable[[FleetEvent], None]
T = TypeVar("T")


class Subscribers(Generic[T]):
    """A thread-safe list of callbacks of one argument: :meth:`subscribe`, and :meth:`now` to call them."""

    def __init__(self) -> None:
        self._callbacks: list[Callable[[T], None]] = []
        self._lock = threading.Lock()

    def subscribe(self, callback: Callable[[T], None]) -> Callable[[], None]:
        """Add ``callback``; returns a function that removes it."""
        with self._lock:
            self._callbacks.append(callback)

        def unsubscribe() -> None:
            with self._lock:
                if callback in self._callbacks:
                    self._callbacks.remove(callback)
        return unsubscribe

    def now(self) -> list[Callable[[T], None]]:
        """The callbacks subscribed now, in the order they came."""
        with self._lock:
            return list(self._callbacks)


class EventBus:
    """Keeps the history of a run's events and fans each out to the subscribers."""

    def __init__(self) -> None:
        self._subscribers: Subscribers[FleetEvent] = Subscribers()
        self._history: list[FleetEvent] = []
        self._lock = threading.Lock()

    def subscribe(self, callback: Subscriber) -> Callable[[], None]:
        """Call ``callback(event)`` for every event from now on; returns a function that unsubscribes."""
        return self._subscribers.subscribe(callback)

    def publish(self, event: FleetEvent) -> None:
        """Record ``event`` and hand it to every subscriber (an exception in one propagates)."""
        with self._lock:
            self._history.append(event)
            subscribers = self._subscribers.now()
        log.info("event %s %s", event.kind, event.payload())
        for callback in subscribers:
            callback(event)

    @property
    def history(self) -> tuple[FleetEvent, ...]:
        """Every event published so far, in order."""
        with self._lock:
            return tuple(self._history)
