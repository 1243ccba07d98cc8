"""suspension: vehicle active suspension driven by electro-hydrostatic actuators.

The Python API (``suspension.api``): ``load_scenario``, ``simulate``, ``compare`` and their
``Scenario``, ``Result`` and ``RunInfo``. The modules below it (``scenario``, ``sim``, ``eha``, …)
stay importable. The API is imported on first use, so the CLI's start-up does not pay for it.
"""

__version__ = "0.1.0"

__all__ = ["Result", "RunInfo", "Scenario", "__version__", "compare", "load_scenario", "simulate"]


def __getattr__(name: str):
    if name in __all__:
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module 'suspension' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
