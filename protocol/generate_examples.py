"""Writes protocol/v1/examples/TYPE.json: example messages generated from the schema, for the
dashboard's tests (web/test/protocol.test.mjs) to feed to its real parsing code; and
web/src/wire-schema.js, the schema's rules (types, ranges, shapes: no descriptions or examples) that
the dashboard checks every message against before it uses one (web/src/wire-check.js).

For each message type (a lower-case entry of `$defs`): a `full` example (every field there, a
nullable one with a value, `examples` values where the schema gives them) and a `minimal` one
(required fields only, null wherever null is allowed). An entry made of `oneOf` branches (`ack`)
gets both for each branch, which the example names (`branch`). Deterministic: the same schema
gives the same files, which tests/test_protocol_schema.py checks against the checked-in ones.

    python protocol/generate_examples.py          # rewrite the examples
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
SCHEMA_PATH = HERE / "v1" / "messages.schema.json"  # what the gateway sends
CONTROLS_PATH = HERE / "v1" / "controls.schema.json"  # what the operator sends
EXAMPLES_DIR = HERE / "v1" / "examples"
WEB_SCHEMA_PATH = HERE.parent / "web" / "src" / "wire-schema.js"
# the JSON Schema keywords that say what a value may be (the rest documents it)
RULE_KEYWORDS = frozenset({
    "type", "$ref", "properties", "required", "additionalProperties", "anyOf", "oneOf", "const", "enum",
    "minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum", "items", "minItems", "maxItems",
    "minLength", "maxLength", "propertyNames",
})


def load_schema(path: Path = SCHEMA_PATH) -> dict[str, Any]:
    return json.loads(path.read_text(encoding="utf-8"))


def message_types(schema: dict[str, Any]) -> list[str]:
    """The message entries of `$defs`: lower-case names (capitals are shapes inside messages)."""
    return [name for name in schema["$defs"] if name[:1].islower()]


class _Generator:
    def __init__(self, schema: dict[str, Any], full: bool) -> None:
        self.defs = schema["$defs"]
        self.full = full

    def resolve(self, node: dict[str, Any]) -> dict[str, Any]:
        while "$ref" in node:
            node = self.defs[node["$ref"].rsplit("/", 1)[-1]]
        return node

    def value(self, node: dict[str, Any]) -> Any:
        node = self.resolve(node)
        if "anyOf" in node:
            branches = [b for b in node["anyOf"] if b.get("type") != "null"]
            if not self.full and len(branches) < len(node["anyOf"]):
                return None
            return self.value(branches[0])
        if "examples" in node:
            return node["examples"][0]
        if "const" in node:
            return node["const"]
        if "enum" in node:
            if not self.full and None in node["enum"]:
                return None
            return next(v for v in node["enum"] if v is not None)
        kinds = node.get("type", "object")
        kinds = [kinds] if isinstance(kinds, str) else list(kinds)
        if not self.full and "null" in kinds:
            return None
        kind = next(k for k in kinds if k != "null")
        if kind == "object":
            props = node.get("properties", {})
            keep = props if self.full else {k: v for k, v in props.items() if k in node.get("required", ())}
            return {k: self.value(v) for k, v in keep.items()}
        if kind == "array":
            count = node.get("minItems", 1 if self.full else 0)
            return [self.value(node.get("items", {})) for _ in range(count)]
        if kind in ("number", "integer"):
            low = node.get("minimum", node.get("exclusiveMinimum"))
            value = 1.5 if low is None else low + (1 if "exclusiveMinimum" in node else 0)
            value = min(value, node.get("maximum", value))
            return int(value) if kind == "integer" else float(value)
        if kind == "string":
            return "text"
        if kind == "boolean":
            return True
        raise ValueError(f"no example for {node}")


def examples_of(schema: dict[str, Any], name: str) -> list[dict[str, Any]]:
    """The examples of one message type: [{"case", "branch"?, "message"}...]."""
    node = schema["$defs"][name]
    branches = [(b["$ref"].rsplit("/", 1)[-1], b) for b in node["oneOf"]] if "oneOf" in node else [(None, node)]
    out = []
    for branch, sub in branches:
        for case in ("full", "minimal"):
            example: dict[str, Any] = {"case": case}
            if branch is not None:
                example["branch"] = branch
            example["message"] = _Generator(schema, case == "full").value(sub)
            out.append(example)
    return out


def render(examples: list[dict[str, Any]]) -> str:
    """One example a line (a diff shows which one changed)."""
    lines = (json.dumps(e, ensure_ascii=False, separators=(", ", ": ")) for e in examples)
    return "[\n" + ",\n".join(lines) + "\n]\n"


def generated_files(schema: dict[str, Any]) -> dict[str, str]:
    """File name -> text of every example file (the messages the gateway sends)."""
    return {f"{name}.json": render(examples_of(schema, name)) for name in message_types(schema)}


def rules_of(node: Any) -> Any:
    """A schema node with only the keywords that constrain a value (RULE_KEYWORDS)."""
    if isinstance(node, list):
        return [rules_of(n) for n in node]
    if not isinstance(node, dict):
        return node
    out: dict[str, Any] = {}
    for key, value in node.items():
        if key not in RULE_KEYWORDS:
            continue
        if key == "properties":
            out[key] = {name: rules_of(v) for name, v in value.items()}
        elif key in ("const", "enum", "required"):
            out[key] = value
        else:
            out[key] = rules_of(value)
    return out


def web_schema_module(schema: dict[str, Any]) -> str:
    """web/src/wire-schema.js: the rules of every `$defs` entry, as one exported object."""
    rules = {name: rules_of(node) for name, node in schema["$defs"].items()}
    return ("// Generated by protocol/generate_examples.py from protocol/v1/messages.schema.json: do not edit.\n"
            "// The rules of every message the gateway sends (types, ranges, shapes); wire-check.js applies them.\n\n"
            f"export const WIRE_DEFS = {json.dumps(rules, ensure_ascii=False, indent=1)};\n")


def main() -> int:
    WEB_SCHEMA_PATH.write_text(web_schema_module(load_schema()), encoding="utf-8")
    print(f"wrote {WEB_SCHEMA_PATH}")
    EXAMPLES_DIR.mkdir(exist_ok=True)
    files = generated_files(load_schema())
    for stale in EXAMPLES_DIR.glob("*.json"):
        if stale.name not in files:
            stale.unlink()
    for name, text in files.items():
        (EXAMPLES_DIR / name).write_text(text, encoding="utf-8")
    print(f"wrote {len(files)} example files to {EXAMPLES_DIR}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
