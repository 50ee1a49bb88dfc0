"""Flat ROS 2 parameter dictionaries: read from a params file, typed access with clear errors.

A cell is one standard ROS 2 parameters file (``/**: ros__parameters:``).  Nested YAML maps
become dotted names exactly as rcl does (``robot: {a: {base: [...]}}`` -> ``robot.a.base``), so
the nodes (which receive the values from rcl) and the CLI (which reads the file here) see the
same dictionary.
"""
from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any, Mapping

import yaml

Params = dict[str, Any]

EMPTY_LIST_HINT = (
    'an empty YAML list [] has no type in ROS 2 parameters; write [""] for a list with no entries'
)


SEED_MAX = 2 ** 32 - 1  # seeds travel as the request's uint32


class ParameterError(ValueError):
    """A cell parameter is missing or invalid.  ``name`` is the offending parameter."""

    def __init__(self, name: str, value: Any, reason: str):
        self.name, self.value, self.reason = name, value, reason
        super().__init__(f"parameter '{name}' = {value!r}: {reason}")


def _flatten(prefix: str, node: Any, out: Params) -> None:
    if isinstance(node, Mapping):
        for key, value in node.items():
            _flatten(f"{prefix}.{key}" if prefix else str(key), value, out)
    elif node is None:
        # rcl refuses a parameter without a value; reading it as "unset" here would let the
        # CLI accept a file the nodes reject (``sig_s: ~`` as the complete graph)
        raise ParameterError(prefix, None, "has no value (a YAML null is no ROS 2 parameter); "
                                           "give a value or leave the parameter out")
    else:
        out[prefix] = node


class _CellLoader(yaml.SafeLoader):
    """PyYAML's safe loader, reading scalars and maps as rcl's parameter parser does."""

    def compose_node(self, parent: yaml.Node | None, index: object) -> yaml.Node | None:  # PyYAML's hook
        # rcl refuses every alias ("Will not support aliasing"): read here, the file would be
        # a cell for the CLI and no cell for the nodes
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.composer.ComposerError(
                None, None,
                                              f"found the alias '*{event.anchor}': ROS 2 parameters files "
                                              f"take no YAML aliases; "
                            "write the value out", event.start_mark)
        return super().compose_node(parent, index)


# rcl reads a number with an exponent but no dot (2e-3, 1E5) as a double, YAML 1.1 as a string
_CellLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float", re.compile(r"^[-+]?[0-9]+(?:\.[0-9]*)?[eE][-+]?[0-9]+$"), list("-+0123456789"))


def _construct_map(loader: _CellLoader, node: yaml.MappingNode) -> dict:
    """A map whose keys are unique: PyYAML keeps the last of repeated keys, rcl merges two
    maps of one name, so the CLI and the nodes would read different cells."""
    loader.flatten_mapping(node)
    seen: dict[Any, int] = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=True)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"key '{key}' appears twice in one map (lines {seen[key]} and "
                            f"{key_node.start_mark.line + 1}); write it once", key_node.start_mark)
        seen[key] = key_node.start_mark.line + 1
    return loader.construct_mapping(node, deep=True)


_CellLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_map)

# The one section a cell file has: every node and the CLI read it, so all see one cell.
_SECTIONS = ("/**", "**")


def yaml_problem(exc: BaseException) -> str:
    """A YAML error in one line: what was found where (line, column: 1-based), after what it
    was doing (PyYAML's and ruamel's own text quote the offending lines under a caret, over
    several lines).  Any other error: its text on one line."""
    marks = ((getattr(exc, "context", None), getattr(exc, "context_mark", None)),
             (getattr(exc, "problem", None), getattr(exc, "problem_mark", None)))
    if not any(text for text, _ in marks):
        return " ".join(str(exc).split())
    return ": ".join(f"{text} (line {mark.line + 1}, column {mark.column + 1})" if mark else text
                     for text, mark in marks if text)


def load_params_file(path: str | Path) -> Params:
    """Read a ROS 2 parameters file into a flat ``{dotted_name: value}`` dict.

    A cell lives in the ``/**`` section.  A section for one node (``/planner_node``) is refused:
    that node would plan in another cell than the others and the CLI read.
    """
    path = Path(path)
    try:
        doc = yaml.load(path.read_text(), Loader=_CellLoader)  # noqa: S506 - a SafeLoader subclass
    except OSError as exc:
        raise ParameterError("params", str(path), f"cannot read file: {exc.strerror}") from exc
    except UnicodeDecodeError as exc:
        raise ParameterError("params", str(path), f"not a UTF-8 text file (byte {exc.start})") from exc
    except yaml.YAMLError as exc:
        raise ParameterError("params", str(path), f"not valid YAML: {yaml_problem(exc)}") from exc
    if not isinstance(doc, Mapping) or not any(section in doc for section in _SECTIONS):
        raise ParameterError("params", str(path),
                             "expected a ROS 2 parameters file ('/**: ros__parameters: ...')")
    others = [str(section) for section in doc if section not in _SECTIONS]
    if others:
        raise ParameterError("params", str(path),
                             f"section '{others[0]}': a cell file gives its parameters under "
                                                  "'/**' only, so that the three nodes and the CLI read one "
                                                  "cell")
    out: Params = {}
    for section in _SECTIONS:
        if section not in doc:
            continue
        body = doc[section]
        if not isinstance(body, Mapping) or "ros__parameters" not in body:
            raise ParameterError("params", str(path), f"section '{section}' has no 'ros__parameters' map")
        parameters = body["ros__parameters"]
        if parameters is not None and not isinstance(parameters, Mapping):
            raise ParameterError("params", str(path),
                                 f"section '{section}': 'ros__parameters' must be a map of "
                                                      f"parameters, got {type(parameters).__name__}")
        _flatten("", parameters or {}, out)
    return out


# ---- typed getters -------------------------------------------------------------------------

_MISSING = object()


def get_int(params: Params, name: str, default: Any = _MISSING, lo: int | None = None,
            hi: int | None = None) -> int:
    value = _get(params, name, default)
    if isinstance(value, bool) or not isinstance(value, int):
        raise ParameterError(name, value, "expected an integer")
    if lo is not None and value < lo:
        raise ParameterError(name, value, f"must be >= {lo}")
    if hi is not None and value > hi:
        raise ParameterError(name, value, f"must be <= {hi}")
    return value


def get_bool(params: Params, name: str, default: Any = _MISSING) -> bool:
    value = _get(params, name, default)
    if not isinstance(value, bool):
        raise ParameterError(name, value, "expected true or false")
    return value


def check_seed(name: str, value: Any) -> int:
    """A seed in [0, SEED_MAX]: larger or negative ones would alias others modulo 2**32."""
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= SEED_MAX:
        raise ParameterError(name, value, f"must be an integer in [0, {SEED_MAX}] (a uint32 seed)")
    return value


def get_float(params: Params, name: str, default: Any = _MISSING, lo: float | None = None,
              hi: float | None = None, lo_open: bool = False) -> float:
    value = _get(params, name, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(name, value, "expected a number")
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(name, value, "must be finite")
    if lo is not None and (value <= lo if lo_open else value < lo):
        raise ParameterError(name, value, f"must be {'>' if lo_open else '>='} {lo}")
    if hi is not None and value > hi:
        raise ParameterError(name, value, f"must be <= {hi}")
    return value


def get_str(params: Params, name: str, default: Any = _MISSING, choices: tuple[str,
                                                                               ...] | None = None) -> str:
    value = _get(params, name, default)
    if not isinstance(value, str):
        raise ParameterError(name, value, "expected a string")
    if choices is not None and value not in choices:
        raise ParameterError(name, value, f"must be one of {', '.join(choices)}")
    return value


def get_str_list(params: Params, name: str, default: Any = _MISSING,
                 allow_empty_marker: bool = False) -> list[str] | None:
    """A string array.  With ``allow_empty_marker``, ``[""]`` means the empty list."""
    value = _get(params, name, default)
    if value is None:
        return None
    _reject_empty_yaml_list(name, value)
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ParameterError(name, value, "expected a list of strings")
    if allow_empty_marker and value == [""]:
        return []
    return list(value)


def get_vector(params: Params, name: str, length: int | None = None, default: Any = _MISSING,
               positive: bool = False) -> list[float]:
    value = _get(params, name, default)
    _reject_empty_yaml_list(name, value)
    if not isinstance(value, list) or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                              for v in value):
        raise ParameterError(name, value, "expected a list of numbers")
    if length is not None and len(value) != length:
        raise ParameterError(name, value, f"expected {length} numbers, got {len(value)}")
    floats = [float(v) for v in value]
    if not all(math.isfinite(v) for v in floats):
        raise ParameterError(name, value, "numbers must be finite")
    if positive and not all(v > 0 for v in floats):
        raise ParameterError(name, value, "numbers must be > 0")
    return floats


def _reject_empty_yaml_list(name: str, value: Any) -> None:
    if isinstance(value, list) and not value:
        raise ParameterError(name, value, EMPTY_LIST_HINT)


def _get(params: Params, name: str, default: Any) -> Any:
    if name in params:
        return params[name]
    if default is _MISSING:
        raise ParameterError(name, None, "is required but missing")
    return default
