"""Campaigns: many runs of one scenario with drawn starts, parameters and faults (``auv-ftc
campaign``): the spec (``spec.py``), the engines that compute a chunk of runs (``engine.py``,
``batch_engine.py``), the execution on a process pool or a Dask cluster (``runner.py``) and the
figures (``figures.py``).
"""
