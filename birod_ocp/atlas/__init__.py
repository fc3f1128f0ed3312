"""Parameter atlases: one scene solved at every point of a grid or sample of scene values, on
this process, local worker processes or a Dask cluster; one tidy table; resumable.

Layers: spec.py (what is asked) -> plan.py (points, rebuild groups, continuation chains) ->
engines/ (serial | processes | Dask, one interface and registry) running worker.py (build once per worker
and NLP signature, warm re-solves) -> checkpoint.py (append as each point finishes, resume) ->
table.py (CSV, Parquet). driver.py ties them; api.py is the Python face, command.py the CLI's;
refine.py bisects where a row predicate changes, solving midpoints with the atlas' job
(Atlas.evaluate).
"""
from .api import atlas, resolve, run_atlas
from .driver import AtlasResult
from .spec import AtlasSpec

__all__ = ["run_atlas", "atlas", "resolve", "AtlasResult", "AtlasSpec"]
