"""Robustness campaigns: how tracking degrades as the model error grows, over many random
plants, for each task law; on all cores of one machine or on a Dask cluster.

- :mod:`.sampling`: the plant families (``table1``, ``restoring``, ``current``, ``generic``)
  and the seeds;
- :mod:`.runner`: :class:`Study` / :func:`run` (one table row per scale, case and law) and
  the ``threads`` and ``dask`` schedulers;
- :mod:`.store`: a campaign's directory: the rows journaled as they finish, resume, the
  canonical ``cases.csv``;
- :mod:`.report`: summary.json's statistics and robustness.png.

Needs the ``robustness`` extra (pandas, tqdm, dask[distributed]): ``pip install
"uvms-osc[robustness]"``. The command line is ``uvms-osc robustness``.
"""

from .report import plot, summarize
from .runner import (
    COLUMNS,
    METRICS,
    SCENARIOS,
    Study,
    default_families,
    metric_columns,
    rerun,
    resolve_study,
    run,
    run_chunk,
    run_name,
)
from .sampling import (
    COEFFICIENT_SETS,
    FAMILIES,
    TABLE1_COEFFICIENTS,
    Current,
    DofFactors,
    PlantSample,
    Restoring,
    SpecPerturbation,
    Table1,
    case_seed,
    family_rng,
    resolve_family,
    sample_plant,
    table1_family,
)

__all__ = [
    "Study",
    "run",
    "run_chunk",
    "run_name",
    "rerun",
    "metric_columns",
    "resolve_study",
    "default_families",
    "COLUMNS",
    "METRICS",
    "SCENARIOS",
    "FAMILIES",
    "COEFFICIENT_SETS",
    "DofFactors",
    "table1_family",
    "TABLE1_COEFFICIENTS",
    "Table1",
    "Restoring",
    "Current",
    "SpecPerturbation",
    "PlantSample",
    "case_seed",
    "family_rng",
    "resolve_family",
    "sample_plant",
    "summarize",
    "plot",
]
