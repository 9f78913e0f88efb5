"""mission_io.cancel: one token, every watcher told once it is set, also one that watches late."""

import threading

from mission_io.cancel import CANCELLED, Cancel


def test_a_watcher_runs_when_cancelled_and_not_after_its_block():
    token, calls = Cancel(), []
    with token.watch(lambda: calls.append("a")):
        assert not token.cancelled and calls == []
        token.cancel(signum=15)
        assert calls == ["a"] and token.cancelled and token.signum == 15
    token.cancel(signum=2)  # again: the first signal is kept, the block's watcher is gone
    assert calls == ["a"] and token.signum == 15
    assert CANCELLED == "interrupted"


def test_a_late_watcher_runs_at_once_and_threads_see_one_state():
    token = Cancel()
    token.cancel()
    calls = []
    with token.watch(lambda: calls.append(1)):
        assert calls == [1]
    seen = []
    t = threading.Thread(target=lambda: seen.append(token.cancelled))
    t.start()
    t.join(5)
    assert seen == [True]
