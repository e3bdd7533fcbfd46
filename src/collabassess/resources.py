"""Files shipped inside the package: bundled specs and the JSON Schema."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

DEFAULT_SPEC = "pih.yaml"


def bundled_spec_path(name: str = DEFAULT_SPEC) -> Path:
    return Path(str(resources.files("collabassess") / "specs" / name))


def bundled_specs() -> list[Path]:
    folder = Path(str(resources.files("collabassess") / "specs"))
    return sorted(folder.glob("*.yaml"))
