"""The Python codec and the TypeScript types agree with the schemas in ``shared/``."""

from __future__ import annotations

import json
import re
import types
import typing
from pathlib import Path

import msgspec
import pytest

from cuffguard.bus import keys, messages

ROOT = Path(__file__).resolve().parents[2]
SCHEMAS = {p.name.removesuffix(".schema.json"): json.loads(p.read_text())
           for p in (ROOT / "shared" / "schemas").glob("*.schema.json")}
TS = (ROOT / "web" / "src" / "contracts.ts").read_text()


def _json_types(hint) -> set[str]:
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        out: set[str] = set()
        for arg in typing.get_args(hint):
            out |= {"null"} if arg is type(None) else _json_types(arg)
        return out
    if origin is typing.Literal:
        return {"string"}
    if origin is list:
        return {"array"}
    return {int: {"integer"}, float: {"number"}, bool: {"boolean"}, str: {"string"}, bytes: {"string"}}[hint]


def _schema_types(prop: dict) -> set[str]:
    t = prop.get("type", "string")
    return set(t) if isinstance(t, list) else {t}


@pytest.mark.parametrize("cls", messages.ALL_TYPES, ids=lambda c: c.__name__)
def test_python_messages_match_schema(cls) -> None:
    tag = cls.__struct_config__.tag
    schema = SCHEMAS[tag]
    props = schema["properties"]
    assert props["type"] == {"const": tag}
    fields = {f.name: f for f in msgspec.structs.fields(cls)}
    assert set(props) - {"type"} == set(fields), "field names differ"
    hints = typing.get_type_hints(cls)
    required = {name for name, f in fields.items() if f.required} | {"type"}
    assert set(schema["required"]) == required
    for name, _f in fields.items():
        assert _schema_types(props[name]) == _json_types(hints[name]), name
        if typing.get_origin(hints[name]) is typing.Literal:
            assert props[name]["enum"] == list(typing.get_args(hints[name])), name
        if name in cls.ARRAYS:
            dtype, shape, finite = cls.ARRAYS[name]
            assert props[name]["x-array"] == {"dtype": dtype, "shape": list(shape), "finite": finite}, name
        else:
            assert "x-array" not in props[name], name
    assert props["v"]["const"] == messages.SCHEMA_VERSION


def test_key_table_matches() -> None:
    table = json.loads((ROOT / "shared" / "keys.json").read_text())
    assert {k["name"]: k["key"] for k in table["keys"]} == keys.TEMPLATES
    for k in table["keys"]:
        if k["message"] is not None:
            assert messages.BY_KEY[k["name"]].__struct_config__.tag == k["message"]
    ts_keys = dict(re.findall(r'^\s+(\w+): "(cuffguard/[^"]+)",$', TS, re.M))
    assert ts_keys == keys.TEMPLATES


def _ts_interfaces() -> dict[str, dict[str, tuple[bool, str]]]:
    out = {}
    for schema_name, body in re.findall(r"/\*\* schema: ([\w.]+) \*/\s*export interface \w+ \{(.*?)\n\}", TS, re.S):
        fields = {}
        for name, optional, ts_type in re.findall(r"^\s+(\w+)(\??): (.+);$", body, re.M):
            fields[name] = (optional == "?", ts_type.strip())
        out[schema_name] = fields
    return out


def _ts_parts(prop: dict) -> set[str]:
    """The TypeScript union members a schema node must be written as (nested arrays and objects too)."""
    if "const" in prop:
        return {json.dumps(prop["const"])}
    if "anyOf" in prop or "oneOf" in prop:
        return set().union(*(_ts_parts(p) for p in prop.get("anyOf", prop.get("oneOf"))))
    expected: set[str] = set()
    for t in _schema_types(prop):
        if t == "null":
            expected.add("null")
        elif t == "string" and prop.get("contentEncoding") == "binary":
            expected.add("Uint8Array")
        elif t == "string" and "enum" in prop:
            expected |= {json.dumps(e) for e in prop["enum"] if e is not None}
        elif t == "array":
            item = " | ".join(sorted(_ts_parts(prop["items"])))
            expected.add(f"({item})[]" if "|" in item else f"{item}[]")
        elif t == "object":
            expected.add(_ts_object(prop))
        else:
            expected.add({"integer": "number", "number": "number", "boolean": "boolean", "string": "string"}[t])
    return expected


def _ts_object(prop: dict) -> str:
    props, extra = prop.get("properties", {}), prop.get("additionalProperties")
    if not props:
        return f"Record<string, {' | '.join(sorted(_ts_parts(extra)))}>" if isinstance(extra, dict) \
            else "Record<string, unknown>"
    req = set(prop.get("required", []))
    return "{ " + "; ".join(f"{n}{'' if n in req else '?'}: {' | '.join(sorted(_ts_parts(p)))}"
                            for n, p in props.items()) + " }"


def _split_union(ts_type: str) -> set[str]:
    """Split a TypeScript union at its top level only (not inside (), {} or <>)."""
    parts, depth, cur = set(), 0, ""
    for ch in ts_type:
        depth += 1 if ch in "({<" else -1 if ch in ")}>" else 0
        if ch == "|" and depth == 0:
            parts.add(cur.strip())
            cur = ""
        else:
            cur += ch
    return parts | {cur.strip()}


def _normal(ts_type: str) -> str:
    """Sort the members of nested unions so their order does not matter."""
    return re.sub(r"(?<=[(<:]) ?([^(){}<>;]*\|[^(){}<>;]*?)(?=[)>;}])",
                  lambda m: " " * m.group(0).startswith(" ") + " | ".join(sorted(_split_union(m.group(1)))),
                  ts_type)


def _ts_matches(ts_type: str, prop: dict) -> bool:
    return {_normal(p) for p in _split_union(ts_type)} == {_normal(p) for p in _ts_parts(prop)}


def _objects(name: str) -> dict[str, dict]:
    """The object schemas in one file: itself, or each ``oneOf`` variant as ``name.<type const>``."""
    schema = SCHEMAS[name]
    if "properties" in schema:
        return {name: schema}
    return {f"{name}.{v['properties']['type']['const']}": v for v in schema["oneOf"]}


@pytest.mark.parametrize("name", sorted(SCHEMAS))
def test_typescript_types_match_schema(name: str) -> None:
    for marker, schema in _objects(name).items():
        _check_interface(marker, schema)


def _check_interface(name: str, schema: dict) -> None:
    ts = _ts_interfaces()
    assert name in ts, f"web/src/contracts.ts has no interface marked 'schema: {name}'"
    props, required = schema["properties"], set(schema["required"])
    assert set(ts[name]) == set(props)
    for field, (optional, ts_type) in ts[name].items():
        assert optional == (field not in required), field
        assert _ts_matches(ts_type, props[field]), f"{name}.{field}: {ts_type} vs {props[field]}"


def test_schema_version_in_typescript() -> None:
    assert re.search(rf"SCHEMA_VERSION = {messages.SCHEMA_VERSION};", TS)
