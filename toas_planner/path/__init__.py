"""Path geometry: NURBS curves, arc-length parametrisation and the built-in path library."""
