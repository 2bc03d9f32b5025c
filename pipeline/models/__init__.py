"""One module per thesis system, each registered by name (DESIGN.md §1)."""

import pipeline.models.flexible_disk_3d  # noqa: F401
from pipeline.models import diff_drive, flexible_wheel_2d, pendulum, rolling_disk  # noqa: F401
from pipeline.models.registry import MODELS, ModelEntry, get_model, model_names

__all__ = ["MODELS", "ModelEntry", "get_model", "model_names"]
