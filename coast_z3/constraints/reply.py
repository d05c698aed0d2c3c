"""The sandboxed child's reply: size-capped, depth-capped and schema-checked before use.

The child runs an untrusted file, so its stdout is untrusted bytes too: the parent reads at
most :data:`MAX_REPLY_BYTES` (a 350 MB reply once took 1.38 GB in the parent), refuses JSON
nested deeper than :data:`MAX_REPLY_DEPTH` (a 985-deep list as a ``reason`` made the
parent's decoder raise ``RecursionError``), and checks every field's type against the schema
below before a :class:`ConstraintSet` is rebuilt from it. The schema is documented in
docs/architecture.md ("The sandbox reply").

    reply      = {"ok": true, "constraints": set} | {"ok": false, "error": error}
    error      = {"kind": "constraint" | "memory", "message": str, "filename": str | null,
                  "line": int | null, "column": int | null}
    set        = {"version": int, "source": str | null, "docstring": str,
                  "constraints": [constraint], "callbacks": []}
    constraint = {"kind": K, "id": str, "reason": str, "line": int | null,
                  "variables": [typed], ...the fields of kind K}
        forbid: "action": pattern, "when": cond | null
        never, always: "condition": cond
        at_most, at_least: "count": int >= 0, "counted": [typed], "condition": cond
        before: "first": pattern, "second": pattern
    typed      = {"name": str, "types": [str]}
    pattern    = {"name": str, "args": [str | null]}
    cond       = {"type": "fact", "predicate": str, "args": [str]}
               | {"type": "equal", "left": str, "right": str}
               | {"type": "not" | "next", "body": cond}
               | {"type": "and" | "or", "items": [cond]}
               | {"type": "exists" | "forall", "variables": [typed], "body": cond}
               | {"type": "const", "value": bool}
"""

from __future__ import annotations

import json
from typing import Any

from ..errors import SandboxError
from .builder import MAX_CONDITION_DEPTH

#: The largest reply read: the file's own source (at most 256 kB) plus thousands of
#: constraints fit many times over.
MAX_REPLY_BYTES = 16_000_000
#: A reply is four levels of envelope plus two JSON levels per condition level.
MAX_REPLY_DEPTH = 2 * MAX_CONDITION_DEPTH + 16

_KINDS = {"forbid": {"action", "when"}, "never": {"condition"}, "always": {"condition"},
          "at_most": {"count", "counted", "condition"},
          "at_least": {"count", "counted", "condition"}, "before": {"first", "second"}}
_COMMON = {"kind", "id", "reason", "line", "variables"}


class _Malformed(Exception):
    """A schema violation at a JSON path (reported as a :class:`SandboxError`)."""


def decode_reply(out: bytes, filename: str) -> Any:
    """The JSON value of the child's stdout; None when it is not UTF-8 JSON at all (the
    child died: the caller says how); a :class:`SandboxError` when it is too large or nested
    too deeply. (Schema: :func:`check_reply`.)"""
    if len(out) > MAX_REPLY_BYTES:
        raise SandboxError(f"stopped: the reply grew past {MAX_REPLY_BYTES // 1_000_000} MB "
                           "(a constraint set that big is not a constraint set)",
                           filename=filename)
    try:
        value = json.loads(out.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        return None
    except RecursionError:
        value = None
        depth_ok = False
    else:
        depth_ok = _depth_at_most(value, MAX_REPLY_DEPTH)
    if not depth_ok:
        raise SandboxError(f"the sandboxed process's reply nests more than {MAX_REPLY_DEPTH} "
                           "levels deep", filename=filename)
    return value


def _depth_at_most(value: Any, limit: int) -> bool:
    stack = [(value, 1)]
    while stack:
        node, depth = stack.pop()
        if depth > limit:
            return False
        if isinstance(node, dict):
            stack.extend((v, depth + 1) for v in node.values())
        elif isinstance(node, list):
            stack.extend((v, depth + 1) for v in node)
    return True


def check_reply(reply: Any, filename: str) -> None:
    """Raise a :class:`SandboxError` naming the first field of ``reply`` that breaks the
    schema (module docstring); return quietly when it conforms."""
    try:
        _check_reply(reply)
    except _Malformed as exc:
        raise SandboxError(f"the sandboxed process's reply is malformed: {exc}",
                           filename=filename) from None


def _check_reply(reply: Any) -> None:
    if not isinstance(reply, dict):
        raise _Malformed(f"reply: expected an object, got {_json_type(reply)}")
    if reply.get("ok") is True:
        _object(reply, "reply", {"ok", "constraints"})
        data = _field(reply, "constraints", dict, "reply")
        _object(data, "constraints", {"version", "source", "docstring", "constraints",
                                      "callbacks"})
        _field(data, "version", int, "constraints")
        _optional(data, "source", str, "constraints")
        _field(data, "docstring", str, "constraints")
        if _field(data, "callbacks", list, "constraints"):
            raise _Malformed("constraints.callbacks: raw Z3 callbacks never cross the sandbox")
        for i, item in enumerate(_field(data, "constraints", list, "constraints")):
            _constraint(item, f"constraints.constraints[{i}]")
        return
    if reply.get("ok") is not False:
        raise _Malformed("reply.ok: expected true or false")
    _object(reply, "reply", {"ok", "error"})
    error = _field(reply, "error", dict, "reply")
    _object(error, "error", {"kind", "message", "filename", "line", "column"})
    if error.get("kind") not in ("constraint", "memory"):
        raise _Malformed("error.kind: expected 'constraint' or 'memory'")
    _field(error, "message", str, "error")
    _optional(error, "filename", str, "error")
    _optional(error, "line", int, "error")
    _optional(error, "column", int, "error")


def _constraint(item: Any, where: str) -> None:
    kind = item.get("kind") if isinstance(item, dict) else None
    if kind not in _KINDS:
        raise _Malformed(f"{where}.kind: expected one of {', '.join(_KINDS)}")
    _object(item, where, _COMMON | _KINDS[kind])
    _field(item, "id", str, where)
    _field(item, "reason", str, where)
    _optional(item, "line", int, where)
    _typed_list(_field(item, "variables", list, where), f"{where}.variables")
    if kind == "forbid":
        _pattern(_field(item, "action", dict, where), f"{where}.action")
        if item.get("when") is not None:
            _cond(item["when"], f"{where}.when")
    elif kind == "before":
        _pattern(_field(item, "first", dict, where), f"{where}.first")
        _pattern(_field(item, "second", dict, where), f"{where}.second")
    else:
        _cond(_field(item, "condition", dict, where), f"{where}.condition")
        if kind in ("at_most", "at_least"):
            count = _field(item, "count", int, where)
            if count < 0:
                raise _Malformed(f"{where}.count: expected a non-negative integer")
            _typed_list(_field(item, "counted", list, where), f"{where}.counted")


def _cond(node: Any, where: str) -> None:
    tag = node.get("type") if isinstance(node, dict) else None
    fields = {"fact": {"predicate", "args"}, "equal": {"left", "right"}, "not": {"body"},
              "next": {"body"}, "and": {"items"}, "or": {"items"},
              "exists": {"variables", "body"}, "forall": {"variables", "body"},
              "const": {"value"}}.get(tag)  # type: ignore[arg-type]
    if fields is None:
        raise _Malformed(f"{where}.type: expected a condition type")
    _object(node, where, fields | {"type"})
    if tag == "fact":
        _field(node, "predicate", str, where)
        _strings(_field(node, "args", list, where), f"{where}.args")
    elif tag == "equal":
        _field(node, "left", str, where)
        _field(node, "right", str, where)
    elif tag in ("and", "or"):
        for i, item in enumerate(_field(node, "items", list, where)):
            _cond(item, f"{where}.items[{i}]")  # depth is already capped by decode_reply
    elif tag == "const":
        _field(node, "value", bool, where)
    else:
        if tag in ("exists", "forall"):
            _typed_list(_field(node, "variables", list, where), f"{where}.variables")
        _cond(_field(node, "body", dict, where), f"{where}.body")


def _pattern(node: dict, where: str) -> None:
    _object(node, where, {"name", "args"})
    _field(node, "name", str, where)
    for i, arg in enumerate(_field(node, "args", list, where)):
        if arg is not None and not isinstance(arg, str):
            raise _Malformed(f"{where}.args[{i}]: expected a string or null")


def _typed_list(items: list, where: str) -> None:
    for i, item in enumerate(items):
        _object(item, f"{where}[{i}]", {"name", "types"})
        _field(item, "name", str, f"{where}[{i}]")
        _strings(_field(item, "types", list, f"{where}[{i}]"), f"{where}[{i}].types")


def _strings(items: list, where: str) -> None:
    for i, item in enumerate(items):
        if not isinstance(item, str):
            raise _Malformed(f"{where}[{i}]: expected a string, got {_json_type(item)}")


def _object(value: Any, where: str, allowed: set[str]) -> None:
    if not isinstance(value, dict):
        raise _Malformed(f"{where}: expected an object, got {_json_type(value)}")
    extra = sorted(set(value) - allowed)
    if extra:
        raise _Malformed(f"{where}: unexpected field {extra[0]!r}")


def _field(data: dict, key: str, kind: type, where: str) -> Any:
    if key not in data:
        raise _Malformed(f"{where}.{key}: missing")
    value = data[key]
    if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
        raise _Malformed(f"{where}.{key}: expected {_names[kind]}, got {_json_type(value)}")
    return value


def _optional(data: dict, key: str, kind: type, where: str) -> None:
    if data.get(key) is not None:
        _field(data, key, kind, where)


_names = {str: "a string", int: "an integer", bool: "true or false", list: "a list",
          dict: "an object"}


def _json_type(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, (int, float)):
        return "a number"
    names: dict[type, str] = {str: "a string", list: "a list", dict: "an object"}
    return names.get(type(value), "a value")
