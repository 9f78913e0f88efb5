"""The measured round trip to one vehicle, and how long a protocol step waits for its answer.

A ground station's step timeout must follow the link it is on: on loopback or a good radio an
answer takes milliseconds and a lost message should be resent quickly; over a 600 ms round trip a
fixed 0.5 s timeout resends every message before its answer can come. :class:`RoundTrip` is the
estimator TCP uses (RFC 6298: a smoothed round trip and its mean deviation, Karn's rule and an
exponential back-off): every answer to a message sent once is a sample, an answer after a resend
is not (it may answer either copy), and a step that timed out makes the waits longer until a clean
sample comes, or an answer as quick as the estimate to a resend (the first copy was lost). One per vehicle on a :class:`mission_io.link.MavLink` (``link.round_trip(sysid)``),
shared by every exchange with that vehicle, so a new exchange starts with what the last one
learnt. The exchanges of :mod:`mission_io.exchanges` ask it for their waits.
"""

from __future__ import annotations

import threading

__all__ = ["RoundTrip", "MIN_WAIT_S", "SLOW_LINK_FACTOR"]

MIN_WAIT_S = 0.1
"""The shortest wait before a resend (unless the caller's ``timeout_s`` is shorter): a loaded
machine's vehicle process can take this long to answer on loopback."""

SLOW_LINK_FACTOR = 4.0
"""The longest wait, in the caller's ``timeout_s``: a round trip this slow is taken as no answer."""

_GRANULARITY_S = 0.02  # RFC 6298's G: the least margin over the smoothed round trip
BACKOFF = 1.5
"""How much longer each wait after a timeout is (RFC 6298 doubles): on a radio link most timeouts are
losses, which a longer wait does not help, so the waits grow gently (0.1, 0.15, 0.22 s...) and a
vehicle that went costs about what the fixed ``timeout_s`` cost."""
_ALPHA, _BETA, _K = 1 / 8, 1 / 4, 4.0


class RoundTrip:
    """RFC 6298 round-trip estimate for one vehicle; thread-safe."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.srtt_s: float | None = None
        self.rttvar_s = 0.0
        self._backoff_s: float | None = None

    def sample(self, rtt_s: float) -> None:
        """One answer to a message sent once, ``rtt_s`` after it went."""
        if not rtt_s >= 0:
            return
        with self._lock:
            if self.srtt_s is None:
                self.srtt_s, self.rttvar_s = rtt_s, rtt_s / 2
            else:
                self.rttvar_s = (1 - _BETA) * self.rttvar_s + _BETA * abs(self.srtt_s - rtt_s)
                self.srtt_s = (1 - _ALPHA) * self.srtt_s + _ALPHA * rtt_s
            self._backoff_s = None

    def answered_resend(self, after_s: float) -> None:
        """A step answered ``after_s`` after its last resend (no sample: it may answer either copy).
        Within the round-trip timeout of the estimate it answers the resend on a link as fast as
        measured: the first copy was lost, not slow, so the back-off ends (on a lossy link each loss
        would otherwise double the waits of the steps after it). A slower answer keeps it."""
        with self._lock:
            if self.srtt_s is not None and after_s <= self.srtt_s + max(_GRANULARITY_S, _K * self.rttvar_s):
                self._backoff_s = None

    def timed_out(self, waited_s: float) -> None:
        """A step waited ``waited_s`` for nothing: the next waits are :data:`BACKOFF` times as long
        (Karn) until a clean sample."""
        with self._lock:
            self._backoff_s = BACKOFF * waited_s

    def wait_s(self, timeout_s: float) -> float:
        """How long a step waits for its answer: the round-trip timeout (``timeout_s`` before any
        sample), backed off after a timeout up to ``timeout_s`` (or twice the round-trip timeout
        where that is longer: a slow link), within [min(``timeout_s``, :data:`MIN_WAIT_S`),
        :data:`SLOW_LINK_FACTOR` x ``timeout_s``]. So a vehicle that is gone costs about what the
        fixed ``timeout_s`` cost, and a lost message on a fast link much less."""
        with self._lock:
            rto = timeout_s if self.srtt_s is None else self.srtt_s + max(_GRANULARITY_S, _K * self.rttvar_s)
            if self._backoff_s is not None:  # at most to timeout_s, or twice the estimate on a slower link
                rto = max(rto, min(self._backoff_s, max(timeout_s, 2.0 * rto)))
        return min(max(rto, min(timeout_s, MIN_WAIT_S)), SLOW_LINK_FACTOR * timeout_s)
