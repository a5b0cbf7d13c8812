"""Data files of the planning package (the synthetic detection model)."""
