"""The models: one module per thesis system, each a Lagrangian declared on the engine
(:mod:`dde.mechanics`), with its defaults, scene, metrics and nominal hooks.

Every module in this package but the helpers (``registry``, ``common``, ``scene``)
registers one :class:`ModelEntry` in :data:`MODELS` when the registry is first read,
so a new model is just a new file; other packages add models through the
``dde.models`` entry point group.
"""

from dde.models.registry import MODELS, ModelEntry, get_model, model_names, register

__all__ = ["MODELS", "ModelEntry", "get_model", "model_names", "register"]
