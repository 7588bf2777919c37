"""Pure conversions between the mapper core and l3_msgs."""

from __future__ import annotations

from l3_common.arrays import flat
from l3_mapper.core import ActionMapping
from l3_msgs.msg import ActionMapping as ActionMappingMsg


def mapping_message(mapping: ActionMapping, source_domain: str, target_domain: str) -> ActionMappingMsg:
    return ActionMappingMsg(
        source_domain=source_domain,
        target_domain=target_domain,
        source_actions=list(mapping.source_actions),
        target_actions=list(mapping.target_actions),
        target_to_source=[int(v) for v in mapping.target_to_source],
        weights=flat(mapping.weights),
        bias=float(mapping.bias),
        iterations=int(mapping.iterations),
    )
