"""The same seed gives identical per-episode results through the node graph and in-process."""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.ros

rclpy = pytest.importorskip("rclpy")


def small_experiment():
    from l3_bringup.experiments.settings import Experiment, load_experiment

    return Experiment(
        load_experiment(
            "mountain_car",
            {
                "trials": 3,
                "seed": 11,
                "source": {"episodes": 6, "domain_options": {"max_steps": 1500}},
                "casebase": {"num_cases": 60},
                "mapping": {"iterations": 200_000, "parallel": 2000},
                "target": {"episodes": 4, "domain_options": {"max_steps": 600}},
            },
        )
    )


def assert_targets_equal(client, exp, case_base, mapping, transfers=None, state_mapping=None) -> dict:
    """Every target learner through the graph and in-process: the same episodes and case
    statistics (and those stored in the case-base node); the graph's curves."""
    from l3_bringup.experiments import inprocess
    from l3_bringup.experiments.graph import curves_of

    out = {}
    for label in exp.labels:
        job = exp.target_job(label, transfers, state_mapping)
        out[label] = curves_of(client.run_job(exp.name, "target", job))
        batch_target = inprocess.run_target(job, case_base, mapping, progress=False)
        np.testing.assert_array_equal(out[label].returns, batch_target.returns, err_msg=label)
        np.testing.assert_array_equal(out[label].heuristic_fraction, batch_target.heuristic_fraction, err_msg=label)
        if batch_target.cases is None:
            assert out[label].cases is None
            continue
        stored = client.case_usage(case_base.name, label)
        assert len(stored) == 1, label
        for key in ("uses", "episodes_used", "mean_return_after_use", "credit", "weight"):
            k = len(getattr(out[label].cases, key))  # (the lockstep runner's arrays stop at its last case)
            np.testing.assert_array_equal(getattr(out[label].cases, key), getattr(batch_target.cases, key)[:k])
            np.testing.assert_array_equal(np.asarray(getattr(stored[0], key))[:k], getattr(out[label].cases, key))
    return out


@pytest.fixture()
def l3_graph(graph):
    from l3_agent.node import AgentNode
    from l3_casebase.node import CaseBaseNode
    from l3_mapper.node import MapperNode
    from l3_sim.node import SimNode

    for ns in ("/g/source", "/g/target"):
        graph.add(SimNode, ns)
    graph.add(CaseBaseNode, "/g/casebase")
    graph.add(MapperNode, "/g/mapper")
    graph.add(AgentNode, "/g/agent")
    graph.spin()
    return graph


def test_graph_equals_batch(l3_graph, ros_context):
    import dataclasses

    from l3_agent.core.job import HeuristicSpec
    from l3_bringup.experiments import inprocess
    from l3_bringup.experiments.graph import GraphClient, curves_of

    exp = small_experiment()
    s = exp.settings
    client = GraphClient("g", context=ros_context)
    try:
        client.wait_for_graph()
        source_job = exp.source_job()
        graph_source = client.run_job(exp.name, "source", source_job)
        batch_source = inprocess.run_source(source_job, "mountain_car_2d", progress=False)
        np.testing.assert_array_equal(curves_of(graph_source).returns, batch_source.curves.returns)
        assert 0 < graph_source["learning_s"] < 600  # the agent's own clock around the job's learning

        name = exp.case_base_name("argmax")
        assert graph_source["case_bases"] == [name]
        graph_cb = client.case_base(name)
        batch_cb = batch_source.case_bases[name]
        np.testing.assert_array_equal(graph_cb.problems, batch_cb.problems)
        np.testing.assert_array_equal(graph_cb.actions, batch_cb.actions)

        seed = int(s["seed"]) + 2
        graph_map = client.learn_mapping(s["mapping"], "mountain_car_2d", "mountain_car_3d", seed)
        batch_map = inprocess.run_mapping(s["mapping"], "mountain_car_2d", "mountain_car_3d", seed)
        np.testing.assert_array_equal(graph_map.target_to_source, batch_map.target_to_source)
        np.testing.assert_allclose(np.reshape(graph_map.weights, (5, 3)), batch_map.weights, rtol=0, atol=1e-15)

        from l3_bringup.experiments.outputs import value_baselines

        exp.settings["algorithms"]["MASTER"] = {"transfer": "master"}  # (its job carries the source weights)
        # pi-reuse draws from its own per-trial streams in the lockstep runner and the batch engine
        exp.settings["algorithms"]["L3 [reuse]"] = {"heuristic": {"type": "cases"},
                                                    "schedule": {"preset": "reuse", "reuse_decay": 0.5}}  # fmt: skip
        # the case-seeded values: both projections' cases queried through the service, summed
        # (episodes long enough for them to reach the goal, where plain SARSA(λ) does not)
        exp.settings["algorithms"]["L3 [values]"] = {"heuristic": {"type": "cases", "use": "values"},
                                                     "domain_options": {"max_steps": 2000}}  # fmt: skip
        # and both: the values and Eq. 3's heuristic, which fades (xi_decay)
        exp.settings["algorithms"]["L3 [both]"] = {"heuristic": {"type": "cases", "use": "both"},
                                                   "schedule": {"preset": "xi_decay", "xi_decay": 0.5}}  # fmt: skip
        transfers, _ = value_baselines(exp, batch_source, batch_map.target_to_source)
        curves = assert_targets_equal(client, exp, batch_cb, batch_map.target_to_source, transfers)
        # the heuristic really acted in the L3 run (the comparison is not vacuous)
        assert curves["L3-SARSA(λ)"].heuristic_fraction.max() > 0
        assert curves["L3-SARSA(λ)"].cases.uses.sum() > 0
        reuse, paper = curves["L3 [reuse]"].heuristic_fraction, curves["L3-SARSA(λ)"].heuristic_fraction
        assert 0 < reuse[:, -1].mean() < reuse[:, 0].mean()  # psi 1, 0.5, 0.25, 0.125: the cases act less
        assert not np.array_equal(reuse, paper)
        values_job = exp.target_job("L3 [values]")
        plain = inprocess.run_target(dataclasses.replace(values_job, heuristic=HeuristicSpec()), None, None,
                                     progress=False)  # fmt: skip
        assert not np.array_equal(curves["L3 [values]"].returns, plain.returns)  # the values steered
        assert curves["L3 [both]"].heuristic_fraction.max() > 0 and curves["L3 [both]"].cases.uses.sum() > 0

        # a case base per trial: each trial's query goes to its own (here the source's cases with
        # the actions turned by the trial's index, so that no two trials' bases agree)
        from l3_agent.core.job import trial_case_base

        own = []
        for t in range(exp.settings["trials"]):
            cb = dataclasses.replace(batch_cb, name=trial_case_base(name, t), actions=(batch_cb.actions + t) % 3)
            client.insert_case_base(cb)
            own.append(cb)
        per_trial = dataclasses.replace(exp.target_job("L3-SARSA(λ)"),
                                        heuristic=dataclasses.replace(values_job.heuristic, use="choice",
                                                                      per_trial=True))  # fmt: skip
        through = curves_of(client.run_job(exp.name, "target", per_trial))
        batch = inprocess.run_target(per_trial, own, batch_map.target_to_source, progress=False)
        np.testing.assert_array_equal(through.returns, batch.returns)
        np.testing.assert_array_equal(through.heuristic_fraction, batch.heuristic_fraction)
        assert not np.array_equal(batch.heuristic_fraction, curves["L3-SARSA(λ)"].heuristic_fraction)
    finally:
        client.destroy()


def test_graph_equals_batch_for_the_humanoid(graph, ros_context):
    """Experiment 2 made tiny: Acrobot source, cases, the Acrobot -> humanoid mapping and the
    three humanoid learners give the same episodes through the nodes as in-process."""
    pytest.importorskip("pybullet")
    from l3_agent.node import AgentNode
    from l3_bringup.experiments import inprocess
    from l3_bringup.experiments.graph import GraphClient, curves_of, node_parameters
    from l3_bringup.experiments.settings import Experiment, load_experiment
    from l3_casebase.node import CaseBaseNode
    from l3_mapper.node import MapperNode
    from l3_sim.node import SimNode

    exp = Experiment(load_experiment("humanoid", {
        "trials": 2, "seed": 5,
        "source": {"episodes": 5, "domain_options": {"max_steps": 400}},
        "mapping": {"iterations": 10000},
        "target": {"episodes": 2, "domain_options": {"episode_s": 1.0}},
        "state_mapping": {"transitions": 800},
    }))  # fmt: skip
    s = exp.settings
    for ns in ("/h/source", "/h/target"):
        graph.add(SimNode, ns)
    graph.add(CaseBaseNode, "/h/casebase")
    graph.add(MapperNode, "/h/mapper", node_parameters(s)["mapper"])
    graph.add(AgentNode, "/h/agent")
    graph.spin()
    client = GraphClient("h", context=ros_context)
    try:
        client.wait_for_graph()
        source_job = exp.source_job()
        graph_source = curves_of(client.run_job(exp.name, "source", source_job))
        batch_source = inprocess.run_source(source_job, "acrobot", progress=False)
        np.testing.assert_array_equal(graph_source.returns, batch_source.curves.returns)
        batch_cb = batch_source.case_bases[exp.case_base_name("non_worst")]
        graph_cb = client.case_base(exp.case_base_name("non_worst"))
        np.testing.assert_array_equal(graph_cb.actions, batch_cb.actions)

        seed = int(s["seed"]) + 2
        graph_map = client.learn_mapping(s["mapping"], "acrobot", "humanoid", seed)
        batch_map = inprocess.run_mapping(
            s["mapping"], "acrobot", "humanoid", seed, None, s["target"]["domain_options"]
        )
        np.testing.assert_array_equal(graph_map.target_to_source, batch_map.target_to_source)

        # L3-Q [auto]'s state mapping: learned by the mapper node stepping the two simulators
        # (the humanoid's options passed on) as in process
        from l3_bringup.experiments.outputs import state_mapping_of

        assert "L3-Q [auto]" in exp.labels
        through = state_mapping_of(exp, client.learn_state_mapping)
        assert through == state_mapping_of(exp)
        curves = assert_targets_equal(client, exp, batch_cb, batch_map.target_to_source, state_mapping=through)
        assert curves["L3-Q"].heuristic_fraction.max() > 0  # cases were retrieved and steered
    finally:
        client.destroy()


def test_the_mapper_node_learns_the_state_mapping_the_batch_learns(l3_graph, ros_context):
    """``learn_state_mapping`` through the mapper node (it steps the two simulator nodes) equals
    the same stage on lockstep domains in-process: the same transitions, so the same choice and
    the same scores; a goal's bad settings are refused with a Status."""
    from l3_bringup.experiments.graph import GraphClient
    from l3_bringup.experiments.outputs import learn_here
    from l3_common.service import RemoteError

    client = GraphClient("g", context=ros_context)
    try:
        client.wait_for_graph()
        args = ("mountain_car_2d", "mountain_car_3d", {}, {"start": "fixed", "max_steps": 400}, 3000, 5, 7, 8)
        through, here = client.learn_state_mapping(*args), learn_here(*args)
        assert through.projections == here.projections and through.action_projection == here.action_projection
        np.testing.assert_array_equal(through.action_maps, here.action_maps)
        np.testing.assert_array_equal(through.scores, here.scores)
        assert (through.target_transitions, through.source_transitions) == (3000, 3000)
        assert sorted(through.projections) == [(0, 1), (2, 3)]
        with pytest.raises(RemoteError, match=r"INVALID_ARGUMENT.*target_options_yaml must be a mapping"):
            client.learn_state_mapping("mountain_car_2d", "mountain_car_3d", {}, [1, 2], 100, 5, 0, 4)
    finally:
        client.destroy()
