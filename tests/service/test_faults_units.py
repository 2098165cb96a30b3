"""Unit tests of the fault-handling logic that the process-level fault tests exercise end to end."""

from __future__ import annotations

from worker.tasks import ConsumeWatch


def test_consume_watch_flags_only_a_long_idle_stretch_with_messages_waiting():
    watch = ConsumeWatch(stall_seconds=10)
    assert not watch.observe(idle=True, depth=3, now=0.0)
    assert not watch.observe(idle=True, depth=3, now=9.0)
    assert watch.observe(idle=True, depth=3, now=10.0)
    # Any observation of a busy worker, an empty queue or a broker that cannot answer starts over.
    for idle, depth in ((False, 3), (True, 0), (True, None)):
        watch = ConsumeWatch(stall_seconds=10)
        watch.observe(idle=True, depth=3, now=0.0)
        assert not watch.observe(idle=idle, depth=depth, now=5.0)
        assert not watch.observe(idle=True, depth=3, now=12.0)
        assert watch.observe(idle=True, depth=3, now=22.0)
