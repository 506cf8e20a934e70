"""brainprog: brain programming of artificial dorsal streams for visual attention and tracking.

The Python API (:mod:`brainprog.api`) is available from the package itself::

    import brainprog
    found = brainprog.detect("horse.jpg", program="table7")

Functions: ``load_program``, ``detector``, ``detect``, ``score``, ``evolve``, ``export``,
``teach``, ``track`` and ``stream`` (``help(brainprog.api)`` documents each, with an example).
"""

__version__ = "0.1.0"

API = ("load_program", "detector", "detect", "score", "evolve", "teach", "track", "stream", "export")
"""The functions of :mod:`brainprog.api`, imported on first use so that ``import brainprog`` stays light."""
__all__ = list(API)


def __getattr__(name: str):
    if name in API:
        from brainprog import api

        return getattr(api, name)
    raise AttributeError(f"module 'brainprog' has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *API])
