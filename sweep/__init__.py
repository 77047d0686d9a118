"""Sweeps over parameters and starts on dask.distributed, streamed into a Parquet dataset.

    selfimpact sweep chi-scan --workers 2          # the paper's fine chi scan on a local cluster
    selfimpact sweep my.toml --scheduler tcp://10.0.0.5:8786 --out scan/ --resume
    selfimpact sweep chi-jump --scene leg.toml --refine 12     # your scene; bisect where the attractor jumps
    selfimpact sweep show sweep-chi-jump 17                    # the simulate command of row 17

Modules: ``spec`` (the TOML spec -> points), ``task`` (one point on a worker, with the worker's model
cache), ``summary`` (what a row records, from the runtime's public Run), ``atomic`` (every file written whole
or not at all), ``dataset`` (the folder checked before a sweep writes, Parquet parts), ``cluster`` (a scheduler
by address, probed within --timeout, or a LocalCluster), ``runner`` (submission, streaming, progress),
``refine`` (bisecting the intervals where neighbouring runs differ), ``show`` (a row's simulate command),
``figures``, ``cli``. Each row's Poincaré section and attractor come from ``analysis.attractor``.
Needs the ``sweep`` extra: ``pip install -e ".[sweep]"``.
"""

from .spec import Point, Spec, SpecError, load, parse

__all__ = ["Point", "Spec", "SpecError", "load", "parse"]
