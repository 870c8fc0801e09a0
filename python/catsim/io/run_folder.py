"""A results folder for one run: checked before any work, locked, backed by its store.

:meth:`RunFolder.open` does, in this order, what must happen before a run computes
anything: the folder is created (or found) and must be a writable folder; an
exclusive lock stops a second run from writing it; a folder that holds an earlier
run is refused unless the run resumes it (same settings: the run header must equal
the stored one, differences named) or overwrites it (catsim's own files are
removed, nothing else). Then the store is created or opened.
"""

from __future__ import annotations

import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from catsim.errors import CatsimError
from catsim.io.encoding import strict_json
from catsim.io.store import STORE_FILE, FolderLock, RunStore, header_differences
from catsim.io.tables import BRANCHES_FILE, SUMMARY_FILE

if TYPE_CHECKING:
    from catsim.optimizers import OptimizerChoice
    from catsim.scenario import Scenario

__all__ = ["RunFolder", "RunFolderError", "holds_a_run", "run_header"]

RESULTS_FILE = "results.json"


class RunFolderError(CatsimError):
    """A results folder that cannot be used for this run."""


def holds_a_run(folder: Path) -> bool:
    """True when ``folder`` holds the results or the store of a catsim run."""
    return (folder / RESULTS_FILE).is_file() or (folder / STORE_FILE).is_file()


def _check_writable(folder: Path, field: str) -> None:
    if folder.exists() and not folder.is_dir():
        raise RunFolderError("exists and is not a folder", field=field, file=folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        # os.access is not enough (read-only mounts, ACLs): write a file for real.
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".catsim-write-test-"):
            pass
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise RunFolderError(
            f"cannot be used as a results folder: {reason}", field=field, file=folder
        ) from None


def _remove_run_files(folder: Path) -> None:
    """Remove the files a catsim run writes (and only those)."""
    names = [RESULTS_FILE, SUMMARY_FILE, BRANCHES_FILE]
    names += [STORE_FILE + suffix for suffix in ("", "-wal", "-shm")]
    for name in names:
        (folder / name).unlink(missing_ok=True)
    for tmp in folder.glob(RESULTS_FILE + ".*.tmp"):  # left by a writer that was killed
        tmp.unlink()
    for plan in (folder / "plans").glob("n*/branch_*.csv"):
        plan.unlink()


class RunFolder:
    """The results folder of a running run: its lock and its store.

    Use as a context manager: the lock is released and the store closed on exit.
    """

    def __init__(self, folder: Path, lock: FolderLock, store: RunStore, resumed: bool) -> None:
        self.folder = folder
        self.lock = lock
        self.store = store
        #: True when the run continues an earlier one from its store.
        self.resumed = resumed

    @classmethod
    def open(
        cls,
        folder: str | Path,
        header: Mapping[str, Any],
        *,
        resume: bool = False,
        overwrite: bool = False,
        field: str = "--out",
    ) -> RunFolder:
        """Check, lock and open ``folder`` for a run with this ``header``.

        Raises
        ------
        RunFolderError
            The folder cannot be written, holds another run (without ``resume`` or
            ``overwrite``), has nothing to resume, or was made with other settings.
        FolderLockedError
            Another catsim process is writing it.
        """
        path = Path(folder)
        _check_writable(path, field)
        lock = FolderLock(path).acquire()
        try:
            if resume:
                store = cls._resume(path, header, field)
            else:
                if holds_a_run(path) and not overwrite:
                    raise RunFolderError(
                        "holds the results of an earlier run; give --resume to continue it "
                        "or --overwrite to replace it",
                        field=field,
                        file=path,
                    )
                _remove_run_files(path)
                store = RunStore.create(path, header)
        except BaseException:
            lock.release()
            raise
        return cls(path, lock, store, resumed=resume)

    @staticmethod
    def _resume(path: Path, header: Mapping[str, Any], field: str) -> RunStore:
        if not (path / STORE_FILE).is_file():
            what = (
                "results written without a store (an older catsim); nothing to resume: "
                "use --overwrite to start again"
                if (path / RESULTS_FILE).is_file()
                else "no run to resume here"
            )
            raise RunFolderError(what, field=field, file=path)
        store = RunStore.open(path)
        # Provenance (where the scenario file was) is kept, not compared.
        diffs = header_differences(
            {k: v for k, v in store.header.items() if k != "provenance"},
            {k: v for k, v in header.items() if k != "provenance"},
        )
        if diffs:
            store.close()
            shown = "; ".join(diffs[:6]) + ("; ..." if len(diffs) > 6 else "")
            raise RunFolderError(
                f"was made with other settings, so it cannot be resumed with these: {shown}",
                field=field,
                file=path,
            )
        return store

    @staticmethod
    def stored_header(folder: str | Path, field: str = "--resume") -> dict[str, Any]:
        """The header of the run stored in ``folder`` (to resume it with its settings)."""
        path = Path(folder)
        if not (path / STORE_FILE).is_file():
            raise RunFolderError("no run to resume here", field=field, file=path)
        with RunStore.open(path) as store:
            return store.header

    def close(self) -> None:
        self.store.close()
        self.lock.release()

    def __enter__(self) -> RunFolder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def run_header(
    kind: str,
    scenario: Scenario,
    optimizer: OptimizerChoice,
    seed: int,
    **settings: Any,
) -> dict[str, Any]:
    """Everything that decides a run's numbers, as stored and compared on resume.

    The scenario as loaded (its file path goes under ``provenance``, which a resume
    does not compare: a moved file is the same run),
    the optimiser with its resolved options, the seed, the run's own ``settings``
    (actuator counts, branch, shared prefixes) and the versions of catsim and NumPy
    (the random streams). The number of workers is left out: it changes no number.
    """
    import numpy

    from catsim import __version__

    scenario_dict = scenario.to_dict()
    source = scenario_dict.pop("source")
    return strict_json(
        {
            "kind": kind,
            "scenario": scenario_dict,
            "optimizer": {
                "name": optimizer.name,
                "options": dict(optimizer.options),
                "resolved_options": optimizer.resolved_options,
            },
            "seed": int(seed),
            "settings": settings,
            "versions": {"catsim": __version__, "numpy": numpy.__version__},
            "provenance": {"source": source},
        }
    )
