"""Vessels: the vessel tree (branches, segments), fractal trees, pieces and centerline files."""
