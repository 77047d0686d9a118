"""Sweeps over parameters and starts on dask.distributed, streamed into a Parquet dataset.

    selfimpact sweep chi-scan --workers 2          # the paper's fine chi scan on a local cluster
    selfimpact sweep my.toml --scheduler tcp://10.0.0.5:8786 --out scan/ --resume

Modules: ``spec`` (the TOML spec -> points), ``task`` (one point on a worker, with the worker's model
cache), ``summary`` (what a row records, from the runtime's public Run), ``atomic`` (every file written whole
or not at all), ``dataset`` (the folder checked before a sweep writes, Parquet parts), ``cluster`` (a scheduler
by address, probed within --timeout, or a LocalCluster), ``runner`` (submission, streaming, progress),
``figures``, ``cli``.
Needs the ``sweep`` extra: ``pip install -e ".[sweep]"``.
"""

from .spec import Point, Spec, SpecError, load, parse

__all__ = ["Point", "Spec", "SpecError", "load", "parse"]
