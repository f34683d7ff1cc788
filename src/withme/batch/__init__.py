"""A whole study at once: ``withme batch MANIFEST --out DIR``.

* :mod:`withme.io.manifest`: the manifest (a row per session);
* :mod:`withme.io.stamps`: content hashes and the stamp of a complete session;
* :mod:`withme.batch.session`: one session, as a worker runs it;
* :mod:`withme.batch.engines`: local worker processes, or a Dask cluster;
* :mod:`withme.batch.study`: the study analysis with the free columns and the failures;
* :mod:`withme.batch.runner`: :func:`run_batch`, all of it.
"""

from withme.batch.runner import BatchResult, run_batch
from withme.batch.session import BatchSettings

__all__ = ["BatchResult", "BatchSettings", "run_batch"]
