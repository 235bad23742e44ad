"""Analysis on top of the model: plant summaries (and, later, metrics and bounds)."""

from .plant import PlantSummary, plant_summary

__all__ = ["PlantSummary", "plant_summary"]
