"""Brain programming: variation, the engine, fitness evaluation."""

__all__ = [
    "caches",
    "cluster",
    "costs",
    "engine",
    "evaluator",
    "fitness",
    "selection",
    "settings",
    "stacks",
    "variation",
    "workers",
]
