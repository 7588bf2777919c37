"""``l3 run --live``: a WebSocket client speaking Foxglove's protocol (foxglove.sdk.v1: the
server's advertise, a subscribe, binary message frames) against the live view of an
in-process run: the curve points it receives are the run's own episode means."""

from __future__ import annotations

import asyncio
import json
import struct
import threading

import numpy as np
import pytest
from layout_panels import layout_panels

pytest.importorskip("foxglove")
websockets = pytest.importorskip("websockets")

SMALL = {"trials": 3, "seed": 2, "source": {"episodes": 20}, "mapping": {"iterations": 50_000, "parallel": 500},
         "target": {"episodes": 6, "domain_options": {"max_steps": 800}}}  # fmt: skip
HUMANOID = {"trials": 2, "source": {"episodes": 30, "domain_options": {"max_steps": 500}},
            "mapping": {"iterations": 2000, "parallel": 10},
            "target": {"episodes": 2, "domain_options": {"episode_s": 0.4}},
            "algorithms": {"Q-learning": {"heuristic": {"type": "none"}}}, "baseline": "Q-learning"}  # fmt: skip


def watch_run(config: str, overrides: dict, topics: list[str]) -> tuple[dict, object]:
    """Run ``config`` in-process under a LiveView while a Foxglove client subscribed to
    ``topics`` collects their messages; (messages by topic, the run's outputs)."""
    from l3_bringup.experiments.settings import Experiment, load_experiment
    from l3_bringup.experiments.stages import run_inprocess
    from l3_bringup.reports.live import LiveView

    exp = Experiment(load_experiment(config, overrides))
    trials = {"source": exp.settings["trials"], **{label: exp.settings["trials"] for label in exp.labels}}
    view = LiveView(exp.name, trials, port=0)
    out: dict = {}
    got: dict[str, list] = {t: [] for t in topics}

    async def client() -> None:
        async with websockets.connect(view.url, subprotocols=["foxglove.sdk.v1"]) as ws:
            channels = {}
            while not set(topics) <= set(channels):
                msg = json.loads(await asyncio.wait_for(ws.recv(), 10))
                if msg["op"] == "advertise":
                    channels.update({c["topic"]: c for c in msg["channels"]})
            ids = {k: channels[t]["id"] for k, t in enumerate(topics)}
            await ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": k, "channelId": c}
                                                                            for k, c in ids.items()]}))  # fmt: skip
            await asyncio.sleep(0.3)  # (the subscription reaches the server before the run starts)
            runner = threading.Thread(target=lambda: out.update(outputs=run_inprocess(exp, workers=1, progress=False,
                                                                                      watch=view.watch())))  # fmt: skip
            runner.start()
            while True:  # until the run has ended and half a second passed without a message
                try:
                    frame = await asyncio.wait_for(ws.recv(), 0.5)
                except TimeoutError:
                    if runner.is_alive():
                        continue
                    break
                if isinstance(frame, bytes) and frame[0] == 0x01:  # message data
                    sub, _log_time = struct.unpack_from("<IQ", frame, 1)
                    got[topics[sub]].append((channels[topics[sub]], frame[13:]))
            runner.join()

    try:
        asyncio.run(client())
    finally:
        view.close()
    return got, out["outputs"]


def test_the_live_curve_reaches_a_foxglove_client_as_the_run_computes_it():
    topics = ["/live/sarsa_lambda/curve", "/live/l3_sarsa_lambda/curve"]
    got, outputs = watch_run("mountain_car", SMALL, topics)
    for topic, label in zip(topics, ("SARSA(λ)", "L3-SARSA(λ)"), strict=True):
        channel = got[topic][0][0]
        assert channel["encoding"] == "json" and channel["schemaEncoding"] == "jsonschema"
        points = [json.loads(payload) for _, payload in got[topic]]
        assert [p["episode"] for p in points] == list(range(6)) and {p["algorithm"] for p in points} == {label}
        returns = outputs.target_returns[label]
        np.testing.assert_allclose([p["mean_return"] for p in points], returns.mean(axis=0))
        np.testing.assert_allclose([p["mean_steps"] for p in points], outputs.target_steps[label].mean(axis=0))
        assert all(p["trials"] == 3 and p["xi"] > 0 for p in points)


def test_a_lockstep_job_shows_its_scene():
    """The humanoid (the lockstep runner): its scene arrives as foxglove.SceneUpdate messages
    (protobuf, the schema the channel advertises)."""
    pytest.importorskip("pybullet")
    topics = ["/live/q_learning/scene", "/live/q_learning/curve"]
    got, _ = watch_run("humanoid", HUMANOID, topics)
    scenes = got["/live/q_learning/scene"]
    assert scenes and scenes[0][0]["schemaName"] == "foxglove.SceneUpdate" and scenes[0][0]["encoding"] == "protobuf"
    updates = [_scene_update(channel, payload) for channel, payload in scenes]
    for update in updates:  # every update draws both robots, each its own entity, apart along y
        robots = {e.id: e for e in update.entities if e.id != "world"}
        assert set(robots) == {"Q-learning/trial0", "Q-learning/trial1"}
        assert all(e.frame_id == "world" and len(e.cubes) + len(e.spheres) >= 4 for e in robots.values())
        ys = [np.mean([c.pose.position.y for c in robots[f"Q-learning/trial{t}"].cubes]) for t in (0, 1)]
        assert ys[1] - ys[0] > 0.5  # (robot_spacing 1 m: two robots are not drawn in one place)
    assert len(got["/live/q_learning/curve"]) == 2


def _scene_update(channel: dict, payload: bytes):
    """``payload`` decoded with the protobuf schema the channel advertised (a FileDescriptorSet,
    base64), by the protobuf runtime rather than the SDK that wrote it."""
    import base64

    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    files = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel["schema"]))
    pool = descriptor_pool.DescriptorPool()
    for f in files.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(channel["schemaName"])).FromString(payload)


def test_the_live_layout_gives_each_learner_its_scene_panel_and_its_own_x_values():
    """Each learner's robots in a 3D panel of their own (every learner's world puts its robots
    at the same places), and every plot series reads its x (the episode) from its own topic."""
    from l3_bringup.reports.layout import live_layout

    panels = layout_panels(json.loads(live_layout(["source", "Q-learning", "L3-Q"])))
    scenes = [list(p["config"]["topics"]) for p in panels if p["panelType"] == "ThreeDee"]
    assert scenes == [["/live/source/scene"], ["/live/q_learning/scene"], ["/live/l3_q/scene"]]
    series = [s for p in panels if p["panelType"] == "Plot" for s in p["config"]["paths"]]
    assert series and all(s["xValuePath"] == s["value"].rsplit(".", 1)[0] + ".episode" for s in series)
