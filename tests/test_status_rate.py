"""usm_msgs_py.status_rate: which lockstep statuses are published."""
from __future__ import annotations

import pytest

from usm_msgs_py.status_rate import StatusRate

MS = 1_000_000


def test_one_status_per_period_and_the_first():
    rate = StatusRate(500 * MS)
    sent = [t for t in range(0, 2000 * MS, 50 * MS) if rate.due(t, 0, "ok", {})]
    assert sent == [0, 500 * MS, 1000 * MS, 1500 * MS]


def test_a_change_of_level_message_or_event_key_goes_through_at_once():
    rate = StatusRate(500 * MS, events=("path_complete",))
    assert rate.due(0, 0, "ok", {"path_complete": "false", "error": "1"})
    assert not rate.due(50 * MS, 0, "ok", {"path_complete": "false", "error": "2"})
    assert rate.due(100 * MS, 0, "ok", {"path_complete": "true", "error": "2"})
    assert rate.due(150 * MS, 1, "ok", {"path_complete": "true"})
    assert rate.due(200 * MS, 1, "holding", {"path_complete": "true"})
    assert not rate.due(250 * MS, 1, "holding", {"path_complete": "true"})
    assert rate.due(700 * MS, 1, "holding", {"path_complete": "true"})      # a period on


def test_period_zero_sends_every_status_and_time_going_back_resets():
    every = StatusRate(0)
    assert all(every.due(t, 0, "ok", {}) for t in range(10))
    rate = StatusRate(500 * MS)
    assert rate.due(1000 * MS, 0, "ok", {})
    assert rate.due(0, 0, "ok", {})              # a restarted clock: not held back
    with pytest.raises(ValueError):
        StatusRate(-1)
