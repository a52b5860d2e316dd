"""BootWatch: a reboot is a time since boot that goes back; reordering and the uint32
wrap are not."""

from __future__ import annotations

import pytest

from mavlink_io.boot_watch import BootWatch
from mavlink_io.wire import build_message


def stamped(ms: int):
    return build_message("SYSTEM_TIME", time_unix_usec=0, time_boot_ms=ms)


def test_a_frame_overtaken_on_the_way_is_not_a_reboot():
    watch = BootWatch()
    assert not watch.observe(stamped(10_000), now_s=100.0)
    assert not watch.observe(stamped(9_700), now_s=100.01)  # 300 ms older, came late
    assert not watch.observe(stamped(10_100), now_s=100.1)
    assert watch.reboots == 0 and watch.time_boot_ms == 10_100


def test_time_since_boot_going_back_is_a_reboot_and_listeners_hear_it():
    watch = BootWatch()
    heard: list[int] = []
    remove = watch.on_reboot(lambda: heard.append(watch.reboots))
    watch.observe(stamped(60_000), now_s=100.0)
    assert watch.observe(stamped(40), now_s=105.0)
    assert heard == [1] and watch.time_boot_ms == 40
    remove()
    watch.observe(stamped(5_000), now_s=110.0)
    assert watch.observe(stamped(10), now_s=112.0)
    assert heard == [1] and watch.reboots == 2


def test_a_short_uptime_reboot_is_told_by_the_boot_instant():
    watch = BootWatch()
    watch.observe(stamped(300), now_s=100.0)  # booted at 99.7
    assert watch.observe(stamped(100), now_s=101.0)  # booted at 100.9: a reboot


def test_the_uint32_wrap_is_not_a_reboot():
    watch = BootWatch()
    watch.observe(stamped((1 << 32) - 1_000), now_s=100.0)
    assert not watch.observe(stamped(500), now_s=101.5)
    assert watch.reboots == 0


def test_messages_without_a_stamp_are_ignored_and_bad_tolerance_is_refused():
    watch = BootWatch()
    assert not watch.observe(build_message("HEARTBEAT", type=2, autopilot=3, base_mode=0,
                                           custom_mode=0, system_status=3,
                                           mavlink_version=3))
    assert watch.time_boot_ms is None
    with pytest.raises(ValueError, match="reorder_tolerance_ms"):
        BootWatch(reorder_tolerance_ms=-1)
