"""Shared by the tests: where the repository and its vendored test data are."""

from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
MODELS = REPO / "tests" / "data" / "models"  # real-world OBJ models, see tests/data/README.md
