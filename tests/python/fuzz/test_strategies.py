"""The fuzz strategies themselves: what they draw stays within the bounds they promise."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from strategies import MAX_GROWN, _paths, mutated

_CHECK = settings(max_examples=100, derandomize=True, database=None, suppress_health_check=list(HealthCheck))


def _longest(doc) -> int:
    return max((len(v) for _, v in _paths(doc) if isinstance(v, list)), default=0)


@_CHECK
@given(doc=mutated([[1.0]] * 600))
def test_grown_lists_stay_within_the_cap(doc):
    """No list is longer than ``MAX_GROWN`` plus one entry per further edit (a "duplicate"):
    three x40 edits of one list once made 512,000 thrusters, and a linear cost a "hang"."""
    assert _longest(doc) <= MAX_GROWN + 2
