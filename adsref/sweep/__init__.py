"""Parameter sweeps: ``run_sweep(path_or_dict, out) -> pandas.DataFrame`` and
``load_results(DIR)``.  Modules: :mod:`~adsref.sweep.spec` (the file and its validation),
:mod:`~adsref.sweep.plan` (points, ids, shared references), :mod:`~adsref.sweep.tasks` (what a worker does),
:mod:`~adsref.sweep.executors` (process pool, Dask), :mod:`~adsref.sweep.store` (crash-safe Parquet),
:mod:`~adsref.sweep.progress`, :mod:`~adsref.sweep.report` (``index.html``), :mod:`~adsref.sweep.run`."""

from adsref.sweep.run import run_sweep
from adsref.sweep.spec import load_sweep
from adsref.sweep.store import load_results

__all__ = ["load_results", "load_sweep", "run_sweep"]
