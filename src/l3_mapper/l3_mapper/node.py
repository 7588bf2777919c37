"""Mapper node: learns the target->source action mapping with the Hebbian network.

Learning (Algorithm 4) drives two simulator nodes through their services: each batch steps
``parallel`` cars of the source and of the target domain with random actions and measures
the velocity changes (Eq. 10).

Peers are named relative to the graph namespace, the parent of this node's namespace (node
``/l3/mapper`` finds ``/l3/source``); absolute names work too.

Services (relative to the node's namespace):
    learn (l3_msgs/srv/LearnMapping): learn a mapping; unset fields take the parameters.
    map (l3_msgs/srv/MapAction): the source action of one target action.
    get_table (l3_msgs/srv/GetMappingTable): the learned mapping with its weights.

Topics: none.

Parameters:
    learning_rate (double, 0.9): alpha of Eq. 5.
    bias (double, -0.01): beta_0 of Eq. 6 (authors' code; the paper says 0.01).
    iterations (int, 500000): random action pairs (code; the paper says 100000).
    activation (string, "code"): "code" (y = +1 iff sum > 0) or "paper" (sum >= 0, Eq. 7).
    parallel (int, 1000): cars stepped per batch in each domain.
    source_sim (string, "source"): namespace of the source simulator node.
    target_sim (string, "target"): namespace of the target simulator node.
    source_consequences (int[], [1]): source state indices whose change measures an action.
    target_consequences (int[], [1, 3]): target state indices whose change measures an action.
    after_reset (string, "pre_reset"): what the first change after a car's reset is measured
        against: "pre_reset" (map2Dto3D.cpp: the velocity before the reset) or "start".
    peer_wait_s (double, 5.0): how long ``learn`` waits for each simulator's services to
        appear before answering UNAVAILABLE (a missing simulator no longer holds the node for
        the 30 s call timeout).
    service_introspection (string, "off"): off | metadata | contents: publish each service's
        request/response events on <service>/_service_event (recorded to the bag).
"""

from __future__ import annotations

import math

from rclpy.node import Node

from l3_common.caller import ServiceCaller, graph_namespace
from l3_common.clients import SimClient
from l3_common.lifecycle import spin_node
from l3_common.service import declare_service_introspection, guarded
from l3_mapper.conversions import mapping_message
from l3_mapper.core import HebbianSettings, VelocityChangeProbe, learn_mapping
from l3_msgs.srv import GetMappingTable, LearnMapping, MapAction


class MapperNode(Node):
    def __init__(self, **kwargs):
        super().__init__("mapper", **kwargs)
        self.declare_parameter("learning_rate", 0.9)
        self.declare_parameter("bias", -0.01)
        self.declare_parameter("iterations", 500_000)
        self.declare_parameter("activation", "code")
        self.declare_parameter("parallel", 1000)
        self.declare_parameter("source_sim", "source")
        self.declare_parameter("target_sim", "target")
        self.declare_parameter("source_consequences", [1])
        self.declare_parameter("target_consequences", [1, 3])
        self.declare_parameter("after_reset", "pre_reset")
        self.declare_parameter("peer_wait_s", 5.0)
        self.mapping = None
        self._domains = ("", "")
        self._caller = ServiceCaller(
            "mapper_client", namespace=graph_namespace(self.get_namespace()), context=self.context
        )
        self.create_service(LearnMapping, "learn", guarded(self, "learn")(self._on_learn))
        self.create_service(MapAction, "map", guarded(self, "map")(self._on_map))
        self.create_service(GetMappingTable, "get_table", guarded(self, "get_table")(self._on_table))
        declare_service_introspection(self)

    def _settings(self, request: LearnMapping.Request) -> HebbianSettings:
        p = self.get_parameter
        return HebbianSettings(
            learning_rate=p("learning_rate").value if math.isnan(request.learning_rate) else request.learning_rate,
            bias=p("bias").value if math.isnan(request.bias) else request.bias,
            iterations=int(request.iterations or p("iterations").value),
            activation=request.activation or p("activation").value,
            parallel=int(request.parallel or p("parallel").value),
        )

    def _on_learn(self, request: LearnMapping.Request, response: LearnMapping.Response):
        if not request.source_domain or not request.target_domain:
            raise ValueError("source_domain and target_domain are required")
        settings = self._settings(request)
        p = self.get_parameter
        seed = int(request.seed)
        source = SimClient(self._caller, p("source_sim").value, request.source_domain, settings.parallel, seed)
        target = SimClient(self._caller, p("target_sim").value, request.target_domain, settings.parallel, seed + 1)
        for sim in (source, target):  # both there, or UNAVAILABLE now
            sim.wait(p("peer_wait_s").value)
        after_reset = p("after_reset").value
        mapping = learn_mapping(
            VelocityChangeProbe(source, list(p("source_consequences").value), after_reset),
            VelocityChangeProbe(target, list(p("target_consequences").value), after_reset),
            settings,
            seed=seed,
        )
        self.mapping = mapping
        self._domains = (request.source_domain, request.target_domain)
        self.get_logger().info(f"learned mapping {mapping.table()}")
        response.mapping = mapping_message(mapping, *self._domains)
        return response

    def _learned(self):
        if self.mapping is None:
            raise RuntimeError("no mapping learned yet: call learn first")
        return self.mapping

    def _on_map(self, request: MapAction.Request, response: MapAction.Response):
        mapping = self._learned()
        index = mapping.map(request.target_action if request.target_action else int(request.target_index))
        response.source_index = index
        response.source_action = mapping.source_actions[index]
        return response

    def _on_table(self, request: GetMappingTable.Request, response: GetMappingTable.Response):
        response.mapping = mapping_message(self._learned(), *self._domains)
        return response

    def destroy_node(self) -> None:
        self._caller.destroy()
        super().destroy_node()


def main(args=None) -> None:
    spin_node(MapperNode, args)


if __name__ == "__main__":
    main()
