"""Cell parameters inside a node: declare what the params file gave, read it as a flat dict.

rcl turns a YAML ``[]`` into a parameter of type NOT_SET, which rclpy cannot declare; that is
caught here and reported with the way to write an empty list.
"""
from __future__ import annotations

from typing import Any

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter

from .cell import Cell, cell_from_params
from .params import EMPTY_LIST_HINT, ParameterError

# Parameters every cell node declares explicitly (the rest of the cell comes from the file).
CORE_PARAMETERS: dict[str, tuple[Parameter.Type, str]] = {
    "arms": (Parameter.Type.STRING_ARRAY, "arm names, n = length"),
    "k": (Parameter.Type.INTEGER, "arms needed to transfer the object, 1 <= k <= n"),
    "sig_s": (Parameter.Type.STRING_ARRAY, 'SIG_s edges "U:V"; [""] = no edge; unset = complete'),
    "sig_h": (Parameter.Type.STRING_ARRAY, 'SIG_h edges "U:V"; [""] = no edge; unset = complete'),
}


def declare_cell_parameters(node: Node) -> dict[str, Any]:
    """Declare the cell's parameters from the node's overrides and return them flat."""
    overrides: dict[str, Parameter] = dict(node._parameter_overrides)  # noqa: SLF001 - rclpy keeps them here
    for name, param in overrides.items():
        if param.type_ == Parameter.Type.NOT_SET:
            raise ParameterError(name, [], EMPTY_LIST_HINT)
    for name, param in overrides.items():
        if not node.has_parameter(name):
            description = CORE_PARAMETERS.get(name, (None, "cell parameter"))[1]
            node.declare_parameter(name, param.value, ParameterDescriptor(description=description, dynamic_typing=True))
    flat: dict[str, Any] = {}
    for name in node._parameters:  # noqa: SLF001
        if name in ("use_sim_time", "start_type_description_service"):
            continue
        param = node.get_parameter(name)
        if param.type_ == Parameter.Type.NOT_SET:
            continue
        value = param.value
        flat[name] = list(value) if isinstance(value, (list, tuple)) or hasattr(value, "tolist") else value
    return flat


def load_node_cell(node: Node, require_geometry: bool = False) -> Cell:
    return cell_from_params(declare_cell_parameters(node), require_geometry=require_geometry)
