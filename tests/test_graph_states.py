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
    model = run("gst", tmp_path, examples=6, steps=40, derandomize=True, context=ros_context)
    for service in ("source/step", "mapper/map"):
        t = model.tally[service]
        assert t["ok"] >= 0.3 * (t["ok"] + t["refused"]), (service, t)
    assert model.tally["casebase/build"]["ok"] > 0 and model.tally["casebase/import"]["ok"] > 0, model.tally
    assert set(model.faults) >= {"casebase killed under an L3 job", "mapper killed under an L3 job"}, model.faults
