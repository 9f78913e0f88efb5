"""``python -m fleet.router`` and :class:`fleet.router.RouterProcess`: a real router process on a
loopback port that client sessions meet through, killed and started again on the same port,
linked to a second router, and refusing what it cannot listen on."""

from __future__ import annotations

import threading
import time
from contextlib import ExitStack

import pytest

from fleet.router import RouterProcess
from fleet.zconfig import ZenohSettings, loopback_endpoint, open_session


def _client(stack: ExitStack, endpoint: str):
    session = open_session(ZenohSettings(connect=(endpoint,), mode="client"))
    stack.callback(session.close)
    return session


def _heard(sub_session, pub_session, key: str, timeout_s: float = 15.0) -> bytes:
    """Put on ``key`` from ``pub_session`` until ``sub_session`` hears it (the subscription must
    first travel through the router); what was heard."""
    got: list[bytes] = []
    heard = threading.Event()

    def on_sample(sample) -> None:
        got.append(sample.payload.to_bytes())
        heard.set()

    sub = sub_session.declare_subscriber(key, on_sample)
    try:
        deadline = time.monotonic() + timeout_s
        while not heard.wait(0.05):
            assert time.monotonic() < deadline, f"nothing on {key} reached the subscriber through the router"
            pub_session.put(key, b"hello")
    finally:
        sub.undeclare()
    return got[0]


def test_two_clients_meet_only_through_the_router_and_again_after_it_restarts():
    endpoint = loopback_endpoint()
    with ExitStack() as stack:
        router = stack.enter_context(RouterProcess((endpoint,)))
        assert router.line.startswith("router ") and router.line.endswith(f"listening on {endpoint}"), router.line
        first_pid = router.pid
        a, b = _client(stack, endpoint), _client(stack, endpoint)
        assert _heard(a, b, "test/router/one") == b"hello"
        router.kill()
        assert router.popen.returncode is not None                     # reaped
        router.restart()
        assert router.pid != first_pid and router.popen.poll() is None
        assert _heard(b, a, "test/router/two") == b"hello"             # the clients found it again


def test_a_router_linked_to_another_carries_between_their_clients():
    a_end, b_end = loopback_endpoint(), loopback_endpoint()
    with ExitStack() as stack:
        stack.enter_context(RouterProcess((a_end,)))
        linked = stack.enter_context(RouterProcess((b_end,), connect=(a_end,)))
        assert linked.line.endswith(f"listening on {b_end}, linked to {a_end}"), linked.line
        assert _heard(_client(stack, a_end), _client(stack, b_end), "test/router/linked") == b"hello"


def test_a_port_already_taken_is_named_and_leaves_no_process():
    endpoint = loopback_endpoint()
    with RouterProcess((endpoint,)):
        second = RouterProcess((endpoint,), ready_timeout_s=20.0)
        with pytest.raises(RuntimeError, match=f"router on {endpoint} did not come up: fleet.router: error: "):
            second.start()
        assert second.popen.returncode == 2                          # main's exit code for a refused setting


def test_kill_before_start_and_twice_is_harmless():
    router = RouterProcess((loopback_endpoint(),))
    router.kill()
    assert router.pid is None
    with router:
        pass
    router.kill()
    assert router.popen.returncode is not None
