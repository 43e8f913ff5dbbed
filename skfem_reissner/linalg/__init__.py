"""Linear algebra below the solvers: assembly plans, band storage, the banded
LU and the assemble-in-sweep solve. It knows nothing of beams."""
