"""Parameter sweeps: one scene over the full grid of some of its numeric keys, rendered on Dask.

:mod:`~phongref.sweep.params` (``--param KEY=VALUES``: keys by their dotted TOML
path, values as ranges or lists), :mod:`~phongref.sweep.grid` (the cells, their
validation and their hashes), :mod:`~phongref.sweep.cell` (one cell, rendered
and written whole where it runs), :mod:`~phongref.sweep.execute` (a local
Dask cluster, a running one, or this process), :mod:`~phongref.sweep.page`
(the gallery page and heat map) and :mod:`~phongref.sweep.run` (all of it, as
``phongref sweep`` runs it).
"""

from phongref.sweep.grid import Cell, build_grid, cell_key
from phongref.sweep.params import Param, ParamError, parse_param
from phongref.sweep.run import Plan, SweepResult, plan_sweep, run_sweep

__all__ = ["Cell", "Param", "ParamError", "Plan", "SweepResult", "build_grid", "cell_key", "parse_param",
           "plan_sweep", "run_sweep"]
