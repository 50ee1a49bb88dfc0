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

# Descriptions of the automaton parameters (every other cell parameter is "cell parameter").
CORE_PARAMETERS: dict[str, str] = {
    "arms": "arm names, n = length",
    "k": "arms needed to transfer the object, 1 <= k <= n",
    "sig_s": 'SIG_s edges "U:V"; [""] = no edge; unset = complete',
    "sig_h": 'SIG_h edges "U:V"; [""] = no edge; unset = complete',
}


def declare_cell_parameters(node: Node) -> dict[str, Any]:
    """Declare the cell's parameters from the node's overrides and return them flat."""
    overrides: dict[str, Parameter] = dict(node._parameter_overrides)  # noqa: SLF001 - rclpy keeps them here
    for name, param in overrides.items():
        if param.type_ == Parameter.Type.NOT_SET:
            raise ParameterError(name, [], EMPTY_LIST_HINT)
    flat: dict[str, Any] = {}
    for name, param in overrides.items():
        if not node.has_parameter(name):
            description = CORE_PARAMETERS.get(name, "cell parameter")
            node.declare_parameter(name, param.value, ParameterDescriptor(description=description, dynamic_typing=True))
        value = node.get_parameter(name).value
        flat[name] = list(value) if isinstance(value, (list, tuple)) or hasattr(value, "tolist") else value
    return flat

def load_node_cell(node: Node, require_geometry: bool = False) -> Cell:
    return cell_from_params(declare_cell_parameters(node), require_geometry=require_geometry)
