"""The beam: sections, node frames, element geometry, the compiled element
kernel and the loads given as scikit-fem forms."""
