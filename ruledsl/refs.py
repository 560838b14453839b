"""``"module:attribute"`` references: the one place that splits and imports them.

``--plant`` may name a plant that is not installed, and a study names its runner so.  (A plant's
spec holds its hooks as Python objects, not names: see :class:`ruledsl.plant.interface.PlantSpec`.)
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["import_ref", "split_ref"]


def split_ref(ref: str) -> tuple[str, str]:
    """``("package.module", "attribute")`` of ``"package.module:attribute"``."""
    mod, _, attr = ref.partition(":")
    return mod, attr


def import_ref(ref: str) -> Any:
    """Import the module of ``ref`` and return its attribute (ImportError, AttributeError as they come)."""
    mod, attr = split_ref(ref)
    return getattr(importlib.import_module(mod), attr)
