"""Figures (matplotlib PNG): an edge of the pipeline; nothing in the core imports it."""
