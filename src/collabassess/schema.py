"""The JSON Schema of spec format v1, generated from the pydantic models."""

from __future__ import annotations

import json
from typing import Any

from collabassess.spec.models import SpecModel

SCHEMA_ID = "https://collabassess.dev/schema/v1/collabassess.schema.json"


def spec_json_schema() -> dict[str, Any]:
    schema = SpecModel.model_json_schema(by_alias=True)
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "$id": SCHEMA_ID,
            **schema, "title": "collabassess spec v1"}


def spec_json_schema_text() -> str:
    return json.dumps(spec_json_schema(), indent=2, sort_keys=False) + "\n"
