"""Results files: runs to and from ``results.json`` and CSV.

Modules: :mod:`~catsim.io.results` (the typed :class:`RunResults` and its JSON form),
:mod:`~catsim.io.folder` (results folders on disk), :mod:`~catsim.io.tables` (the CSV
files), :mod:`~catsim.io.encoding` (strict JSON, records field by field),
:mod:`~catsim.io.provenance` (versions and optimiser settings of a run).
"""

from catsim.io.folder import default_out_dir, load_results, save_results, save_selection, save_track
from catsim.io.results import FORMAT, FORMAT_VERSION, RESULTS_FILE, ResultsError, RunResults

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "RESULTS_FILE",
    "ResultsError",
    "RunResults",
    "default_out_dir",
    "load_results",
    "save_results",
    "save_selection",
    "save_track",
]
