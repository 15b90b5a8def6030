"""Stop reasons are an enum in the solver and plain strings in every file: packed stages,
checkpoints and reports keep the values they always had."""

import json

from solver.types import StopReason

WRITTEN = {
    "STOP_DISTANCE": "stop-distance",
    "MAX_SCALE": "max-scale",
    "GROWTH_STALLED": "growth-stalled",
    "REFINED": "refined",
    "MAX_ITERATIONS": "max-iterations",
    "INTERRUPTED": "interrupted",
    "BASELINE": "cavd",
}


def test_every_reason_keeps_its_written_value():
    assert {r.name: r.value for r in StopReason} == WRITTEN


def test_a_reason_is_written_as_its_string_everywhere():
    reason = StopReason.GROWTH_STALLED
    assert str(reason) == f"{reason}" == "growth-stalled"
    assert json.dumps({"stop_reason": reason}) == '{"stop_reason": "growth-stalled"}'
    # A string read back from a file compares equal to the member.
    assert "growth-stalled" == reason and StopReason("growth-stalled") is reason
