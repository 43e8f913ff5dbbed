"""Applications built on the package: the adhesive shear test, parameter
studies and sweeps on Dask, calibration to measured curves."""
