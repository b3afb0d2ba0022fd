# Software of every rule (used with --use-conda; a venv from the README works without it): the package's runtime
# dependencies with pyproject.toml's lower bounds (tests/test_workflow.py checks that the two lists agree).
# fvk itself is not in it (Snakemake copies this file, so a pip install of the checkout by path cannot resolve):
# under --use-conda the rules put this checkout on the jobs' PYTHONPATH; without conda they run the installed fvk.
channels:
  - conda-forge
dependencies:
  - python >=3.11
  - numpy >=1.26
  - scipy >=1.11
  - pyfftw >=0.13
  - mpi4py >=3.1
  - mpich                # the `mpi` extra of pyproject.toml (conda-forge: with its mpiexec)
  - h5py >=3.8
  - netcdf4 >=1.6
  - xarray >=2023.6
  - pyyaml >=6
  - jsonschema >=4
  - matplotlib-base >=3.7
