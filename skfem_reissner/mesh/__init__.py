"""Line meshes in 3-D and their builders, mesh files, the beam dofs
(:class:`ElementLineBeamP1`) and the mapping of a line mesh."""
