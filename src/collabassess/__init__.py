"""collabassess: task-level performance assessment of collaborative robot systems."""

from __future__ import annotations

from typing import Any

__version__ = "0.1.0"
__all__ = ["__version__", "evaluate", "export_variant", "from_dict", "from_model", "load",
           "select_variant", "validate_files", "whatif_for_spec"]


def __getattr__(name: str) -> Any:
    # Keep `import collabassess` light: the API pulls numpy, networkx and pydantic.
    if name in __all__ and name != "__version__":
        from collabassess import api

        return getattr(api, name)
    raise AttributeError(name)
