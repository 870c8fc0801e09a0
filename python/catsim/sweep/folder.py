"""A sweep's results folder: its store (``results.sqlite``), the table and the figures.

The store is the record: its header is the study (every case's scenario and
optimiser), its units the finished branch groups, its ``case`` entries the case
summaries. ``sweep.csv``, ``robust.csv`` (robustness studies) and ``figures/`` are
views, rebuilt from it (:func:`write_views`, which ``catsim report`` calls too).
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

from catsim.io.store import STORE_FILE, RunStore, StoreError
from catsim.sweep.summary import ROBUST_ROWS_HEADER, robust_rows, table_header, table_rows

__all__ = ["TABLE_FILE", "SweepRecord", "is_sweep_folder", "read_sweep", "write_views"]

TABLE_FILE = "sweep.csv"
#: Per branch of a robustness study: successes, probability, Wilson interval.
ROBUST_FILE = "robust.csv"
FIGURES_DIR = "figures"


class SweepRecord:
    """What a sweep folder's store holds, read back."""

    def __init__(self, folder: Path, header: dict[str, Any], summaries: dict[str, Any]) -> None:
        self.folder = folder
        self.header = header
        self.summaries = summaries

    @property
    def order(self) -> list[str]:
        """Case keys in study order."""
        return list(self.header.get("cases", {}))

    @property
    def designs(self) -> list[str]:
        return list(self.header.get("designs", {}))

    @property
    def vessels(self) -> list[str]:
        return list(self.header.get("vessels", []))

    @property
    def complete(self) -> bool:
        return all(k in self.summaries for k in self.order)

    def rows(self) -> list[list[str]]:
        return table_rows(self.summaries, self.order)

    @property
    def columns(self) -> tuple[str, ...]:
        """The table's header (robust columns included when the study has them)."""
        return table_header(self.summaries)


def is_sweep_folder(folder: str | Path) -> bool:
    """True when ``folder`` holds the store of a sweep."""
    path = Path(folder)
    if not (path / STORE_FILE).is_file():
        return False
    try:
        with RunStore.open(path) as store:
            return store.header.get("kind") == "sweep"
    except StoreError:
        return False


def read_sweep(folder: str | Path) -> SweepRecord:
    """The header and case summaries of the sweep stored in ``folder``."""
    path = Path(folder)
    with RunStore.open(path) as store:
        header = store.header
        if header.get("kind") != "sweep":
            raise StoreError("holds a run that is not a sweep", file=path, field="meta.header")
        return SweepRecord(path, header, store.units("case"))


def write_views(record: SweepRecord) -> list[Path]:
    """Write ``sweep.csv`` and the figures of ``record`` into its folder."""
    from catsim.sweep.figures import make_sweep_figures

    table = record.folder / TABLE_FILE
    with table.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(record.columns)
        writer.writerows(record.rows())
    written = [table]
    robust = robust_rows(record.summaries, record.order)
    if robust:  # a robustness study: per branch, the success probability and interval
        path = record.folder / ROBUST_FILE
        with path.open("w", newline="", encoding="utf-8") as fh:
            writer = csv.writer(fh)
            writer.writerow(ROBUST_ROWS_HEADER)
            writer.writerows(robust)
        written.append(path)
    if record.summaries:
        written += make_sweep_figures(
            record.summaries, record.designs, record.vessels, record.folder / FIGURES_DIR
        )
    return written
