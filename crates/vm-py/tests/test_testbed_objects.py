"""Every one of the thesis' 23 objects through the shaking protocol with its default
object-centric controller (configs/, the default Shadow servo, quick timings): the testbed's
claim in REPORT.md, object by object (issue 18 item 4: no silent subset).

The criterion, stated once: an object **holds** when it scores at least ``HOLDS`` (it stays in
the hand through the lift and at least the first two shaking stages). Where the default
controller misses it today, the object is listed in ``KNOWN_MISSES`` with the score measured
here (``python -m vmgrasp.testbed.bench --strategy object-centric --grasp all --quick``) and
why; the test then asserts that measured score within one point, so a change that makes it
better or worse fails and the table (and REPORT.md) must be brought up to date.
"""

from __future__ import annotations

import pytest

from vmgrasp.testbed import ProtocolConfig, load_objects, run_trial
from vmgrasp.testbed.bench import make_controller

#: Score (Table 4.1) at or above which an object holds: 4 = fell in the last shaking stage or
#: held to the end.
HOLDS = 4

#: Score tolerance of a known miss (scores are integers; a trial near a stage boundary may
#: move by one between builds of the physics engine).
MISS_TOLERANCE = 1

#: Objects the default object-centric controller does not hold with quick timings: name →
#: (measured score, why). REPORT.md "Issue 13" has the analysis. None since 2026-12-24 (the
#: two books, hunger_games 3 and sapiens 1, hold with the lateral pinch thumb up).
KNOWN_MISSES: dict = {}

OBJECTS = load_objects()


def test_the_object_table_is_the_thesis_23_and_every_miss_names_one_of_them():
    names = {o.name for o in OBJECTS}
    assert len(names) == 23
    assert set(KNOWN_MISSES) <= names


@pytest.mark.parametrize("name", [o.name for o in OBJECTS])
def test_default_object_centric_controller_on_every_object(name):
    o = next(o for o in OBJECTS if o.name == name)
    r = run_trial(make_controller("object-centric", o), o, ProtocolConfig.quick())
    assert r.contacts_at_start == 0
    detail = (r.score, r.dropped_in, r.slip_mm, r.grip_closed_N)
    if name in KNOWN_MISSES:
        measured, why = KNOWN_MISSES[name]
        assert abs(r.score - measured) <= MISS_TOLERANCE, (f"known miss ({why}) measured {measured}", detail)
    else:
        assert r.score >= HOLDS, detail
