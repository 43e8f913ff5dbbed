"""The discrete system of a model, its state, Newton's method, path
following, results, error estimates and refinement to a tolerance."""
