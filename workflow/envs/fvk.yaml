# Software of every rule (used with --use-conda; a venv from the README works without it).
# The rules run `python -m fvk.cli` with PYTHONPATH pointing at this checkout.
channels:
  - conda-forge
dependencies:
  - python >=3.11
  - numpy
  - scipy
  - pyfftw
  - mpi4py
  - mpich
  - h5py
  - netcdf4
  - xarray
  - pyyaml
  - matplotlib
