"""Batch processing of whole asset libraries on Dask (``artbody batch``; the ``batch`` extra).

Public API::

    from usd_artbody.batch import load_recipe, run_batch
    result = run_batch(load_recipe("recipe.toml"), "out/", workers=2)
    result.rows        # one manifest row per input (see manifest.py)
    result.manifest    # out/manifest.json

Modules: :mod:`.recipe` (the TOML), :mod:`.plan` (inputs to tasks, up to date),
:mod:`.worker` (one input on a worker, atomic outputs), :mod:`.engine` (Dask, retries,
progress), :mod:`.manifest`, :mod:`.cli`. Dask is imported only when a batch runs.
"""

from usd_artbody.batch.engine import BatchResult, run_batch
from usd_artbody.batch.recipe import Recipe, load_recipe, parse_recipe

__all__ = ["BatchResult", "Recipe", "load_recipe", "parse_recipe", "run_batch"]
