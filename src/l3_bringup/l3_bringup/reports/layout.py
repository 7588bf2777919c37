"""Foxglove layouts that open a run ready to watch (``foxglove.layouts``, the SDK's own model).

``graph_layout(namespace, learners)``: a recorded or live node graph under ``/<namespace>``: a
3D panel on each simulator's ``markers`` (the robots or cars, ``world`` frame), plots of the
agent's ``curve`` per learner it runs, each series against its own messages' episode (mean
return; rewarded steps, the humanoid's goals; xi and the heuristic share; agent-steps per
second) and the target's joint angles. ``live_layout(learners)``: the same for ``l3 run
--live`` (``/live/<learner>/curve``, and a 3D panel per learner on its ``/scene``). Every
graph run writes ``foxglove_layout.json`` beside its bag and every live run in its folder;
``l3 layout`` writes one for any namespace. Import it in Foxglove (Layouts -> Import from
file), then open the bag or the connection.
"""

from __future__ import annotations

from l3_bringup.reports.live import topic_name

CURVE_PLOTS = (  # (title, the curve point's fields)
    ("return per episode (mean over trials)", ("mean_return",)),
    ("rewarded steps per episode (the humanoid's goals)", ("mean_rewarded_steps",)),
    ("heuristic weight ξ and share of decisions it changed", ("xi", "heuristic_fraction")),
    ("agent-steps per second", ("agent_steps_per_s",)),
)


def _layout(scenes: list[tuple[str, list[str]]], curve_series: list[tuple[str, str]], extra_plots=()) -> str:
    """A 3D panel per (title, marker topics) of ``scenes`` beside a stack of plots: per
    ``CURVE_PLOTS`` entry one series per (curve path, label) of ``curve_series`` and field, each
    against its own messages' ``.episode`` field."""
    import foxglove.layouts as fl

    panels = [
        fl.ThreeDeePanel(title=title, config=fl.ThreeDeeConfig(
            fixed_frame="world", follow_tf="world",
            topics={t: fl.BaseRendererRosMarkerTopicSettings(visible=True) for t in topics}))
        for title, topics in scenes
    ]  # fmt: skip
    plots = []
    for title, fields in CURVE_PLOTS:
        series = [fl.PlotSeries(value=f"{path}.{f}", x_value_path=f"{path}.episode", enabled=True,
                                label=f"{label} {f}" if len(fields) > 1 else label)
                  for path, label in curve_series for f in fields]  # fmt: skip
        config = fl.PlotConfig(paths=series, x_axis_val="custom", x_axis_label="episode")
        plots.append(fl.PlotPanel(title=title, config=config))
    plots += list(extra_plots)

    def column(items) -> object:
        return fl.SplitContainer(direction="column", items=[fl.SplitItem(content=i, proportion=1.0) for i in items])

    sides = [fl.SplitItem(content=column(panels), proportion=1.2), fl.SplitItem(content=column(plots), proportion=1.0)]
    content = fl.SplitContainer(direction="row", items=sides)
    return fl.Layout(content=content).to_json()


def graph_layout(namespace: str, learners: list[str], joints: bool = False) -> str:
    """The layout of a node graph under ``/<namespace>`` running (or recorded with) ``learners``,
    the learners the agent node runs (those it publishes the curve of); the source and the
    target simulator in a 3D panel each; ``joints``: the target publishes ``joint_states`` (a
    domain with joints, the humanoid), plotted too."""
    import foxglove.layouts as fl

    ns = "/" + namespace.strip("/")
    curve = f"{ns}/agent/curve"
    series = [(f'{curve}{{algorithm=="{label}"}}', label) for label in learners]
    angles = fl.PlotPanel(title="target joint angles (rad, trial 0)", config=fl.PlotConfig(
        paths=[fl.PlotSeries(value=f"{ns}/target/joint_states.position[{k}]", label=name, enabled=True)
               for k, name in enumerate(("hip", "knee", "ankle"))]))  # fmt: skip
    scenes = [("the source simulator", [f"{ns}/source/markers"]), ("the target simulator", [f"{ns}/target/markers"])]
    return _layout(scenes, series, [angles] if joints else [])


def live_layout(learners: list[str]) -> str:
    """The layout of an in-process run's live view (``l3_bringup.reports.live``): each learner's
    scene in a 3D panel of its own."""
    names = [topic_name(label) for label in learners]
    curves = [(f"/live/{n}/curve", label) for n, label in zip(names, learners, strict=True)]
    return _layout([(label, [f"/live/{n}/scene"]) for n, label in zip(names, learners, strict=True)], curves)
