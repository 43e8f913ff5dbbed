"""Output: recorders of results, VTK files for ParaView, pictures."""
