"""Where the shipped data lives."""

from pathlib import Path

DATASETS = Path(__file__).resolve().parent.parent / "datasets"


def dataset(*parts: str) -> Path:
    """Path of a shipped dataset file, e.g. ``dataset("pavements", "flexible.toml")``."""
    return DATASETS.joinpath(*parts)
