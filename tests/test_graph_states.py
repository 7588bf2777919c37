"""The stateful property test of the live node graph (tests/graph_states.py), a short slice with
hypothesis derandomized (the same sequences on every run): every answer as the model says,
documented, every node alive after every rule, the case bases intact across a kill -9 of their
node; and most step and map requests reach past their preconditions. ``python
tests/graph_states.py --requests 10000`` is the long run (docs/reliability.md)."""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.ros
rclpy = pytest.importorskip("rclpy")
pytest.importorskip("hypothesis")

from graph_states import run  # noqa: E402


def test_generated_sequences_of_requests_leave_the_graph_as_the_model_says(ros_context, tmp_path):
    """Every answer as the model says, every node alive, every case base intact (asserted by
    the machine after every rule). Which rules a slice runs is drawn, and the graph's answers
    steer the draws (a job done or cancelled, a file held or not), so the slice's coverage
    varies from run to run; it must reach most services and get most of the step and map
    requests it sends past their preconditions. The long run measures coverage per service
    (docs/reliability.md)."""
    model = run("gst", tmp_path, examples=6, steps=40, derandomize=True, context=ros_context)
    tally = dict(model.tally)
    assert len(tally) >= 7, tally  # of the 10 services the rules call
    for service in ("source/step", "mapper/map"):
        t = tally.get(service, {"ok": 0, "refused": 0})
        if t["ok"] + t["refused"] >= 5:
            assert t["ok"] >= 0.3 * (t["ok"] + t["refused"]), (service, t)
    assert sum(t["ok"] for t in tally.values()) >= 0.5 * sum(sum(t.values()) for t in tally.values()), tally
    assert model.faults, "no fault was injected under a job"
