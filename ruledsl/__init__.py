"""ruledsl: rule-based operator models for working machines.

Rules written in a small text language are parsed, checked against what a plant offers, and
compiled into fast STEP blends with phases, latches, integrators, ramps and timers.  See
``docs/language.md`` and ``docs/architecture.md``.
"""

from __future__ import annotations

__version__ = "0.1.0"

from .errors import (  # noqa: E402
    CheckError,
    ConfigError,
    DslSyntaxError,
    ExampleFailure,
    PlantError,
    RuledslError,
    RunError,
)

__all__ = [
    "__version__",
    "RuledslError",
    "DslSyntaxError",
    "CheckError",
    "ConfigError",
    "PlantError",
    "RunError",
    "ExampleFailure",
]

# The language API (load, evaluate, ...) is re-exported here once ruledsl.api exists.
try:  # pragma: no cover - removed when the language lands
    from .api import *  # noqa: F401,F403,E402
    from .api import __all__ as _api_all  # noqa: E402

    __all__ += list(_api_all)
except ModuleNotFoundError as _exc:  # pragma: no cover
    if _exc.name != "ruledsl.api":
        raise
