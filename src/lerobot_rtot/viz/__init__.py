"""Live views in rerun."""
