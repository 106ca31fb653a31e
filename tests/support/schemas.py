"""The protocol's JSON Schemas and message types, and what an independent JSON Schema validator says of a payload."""

from __future__ import annotations

import json

import jsonschema

from swarm.protocol import docs as protocol_docs
from swarm.protocol.messages import MESSAGE_TYPES

__all__ = ["SCHEMAS", "TYPES", "schema_accepts"]

SCHEMAS = protocol_docs.schemas()
TYPES = {protocol_docs.tag(kind): kind for kind in MESSAGE_TYPES}


def schema_accepts(payload: bytes) -> bool:
    """What a standard JSON parser and JSON Schema validator say of a payload (NaN and Infinity are not JSON)."""
    try:
        message = json.loads(payload, parse_constant=lambda name: (_ for _ in ()).throw(ValueError(name)))
    except ValueError:
        return False
    if not isinstance(message, dict) or message.get("type") not in SCHEMAS:
        return False
    return jsonschema.Draft202012Validator(SCHEMAS[message["type"]]).is_valid(message)
