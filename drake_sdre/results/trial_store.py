"""Every finished trial on disk as it finishes: the resumable store of ``run`` and
``serve`` (docs/method.md §12).

A run keeps its finished trials in OUT/.run/ (``serve``: OUT/.serve/), one file a trial
written atomically as the trial ends (its record, the table it ran with, the table learned
from it, its data and, on the wire, its cycles' timing), with the run's settings in
plan.json. A crash (SIGKILL, a power cut) loses at most the trial under way; ``--resume``
carries on from the next trial with the last good table. A run whose results are written
removes the folder.
"""

from __future__ import annotations

import io
import json
import shutil
import zipfile
from pathlib import Path

import numpy as np

from drake_sdre.core.errors import ScenarioError, StoreError, error_detail
from drake_sdre.experiments.settings import Scenario
from drake_sdre.experiments.trials import TrialHistory, TrialRecord
from drake_sdre.learning.trial_data import TrialData
from drake_sdre.results.store import atomic_write

__all__ = [
    "TrialStore",
]

_PLAN = "plan.json"


def _comparable(scenario: Scenario) -> dict:
    """The settings a resumed run must share with the stored one (all but the number of
    trials), as JSON values."""
    settings = json.loads(json.dumps(scenario.settings(), default=str))
    settings.pop("trials")
    return settings


class TrialStore:
    """The finished trials of an unfinished ``command`` run ("run" or "serve") in
    OUT/.COMMAND/."""

    def __init__(self, out: Path, command: str = "run"):
        self.command = command
        self._run = "run" if command == "run" else f"{command} run"  # in messages
        self.folder = Path(out) / f".{command}"
        self.cycles: list[dict[str, np.ndarray]] = []  # each stored trial's loop timing

    def trial_files(self) -> list[Path]:
        """The finished trials' files, in order."""
        return sorted(self.folder.glob("trial-*.npz"))

    def is_unfinished(self) -> bool:
        """Whether an unfinished run is stored here (its plan or any trial)."""
        return (self.folder / _PLAN).is_file() or bool(self.trial_files())

    def begin(self, scenario: Scenario, grid: np.ndarray, resume: bool) -> TrialHistory:
        """The history to carry on from: empty for a new run, the stored trials with
        ``resume``.

        Raises:
            ScenarioError: an unfinished run is there and no ``resume``; ``resume`` with
                nothing to resume, or with other settings than the stored run's.
            StoreError: the plan or a stored trial does not load.
        """
        if not resume:
            if self.is_unfinished():
                raise ScenarioError(self.unfinished_message())
            shutil.rmtree(self.folder, ignore_errors=True)
            self.folder.mkdir(parents=True)
            atomic_write(self.folder / _PLAN, (json.dumps(
                {"command": self.command, "scenario": scenario.name,
                 "settings": _comparable(scenario)}, indent=2) + "\n").encode())
            return TrialHistory(grid=grid.copy())
        self.check_settings(scenario)
        history = TrialHistory(grid=grid.copy())
        for number, path in enumerate(self.trial_files(), 1):
            record, table, data, next_table, cycles = self._read(path)
            if record.trial != number:
                raise StoreError(f"{path}: holds trial {record.trial} where trial {number} "
                                 "belongs; the stored run is incomplete")
            history.records.append(record)
            history.tables.append(table)
            history.data.append(data)
            self.cycles.append(cycles)
            if next_table is not None:  # a trial the robot stopped keeps the last good one
                history.last_good_table = next_table
        return history

    def check_settings(self, scenario: Scenario) -> None:
        """Refuses to resume the stored run with ``scenario``'s settings where they differ
        (but for the number of trials).

        Raises:
            ScenarioError: nothing to resume, or the first setting that differs, in one line.
            StoreError: the plan does not load.
        """
        stored = self._plan()["settings"]
        mine = _comparable(scenario)
        for key in sorted(set(stored) | set(mine)):
            if mine.get(key) != stored.get(key):
                raise ScenarioError(f"--resume: the stored run has {key} = "
                                    f"{stored.get(key)!r}, this one {mine.get(key)!r}; "
                                    "resume with the same settings")

    def unfinished_message(self) -> str:
        """The one line that refuses a new run over this unfinished one."""
        count = len(self.trial_files())
        return (f"{self.folder.parent} holds an unfinished {self._run} ({count} "
                f"trial{'' if count == 1 else 's'} finished); give --resume to carry on, or "
                "choose another --out")

    def nothing_to_resume_message(self) -> str:
        """The one line that refuses ``--resume`` where no run is unfinished."""
        return (f"nothing to resume in {self.folder.parent} (no unfinished {self._run}); run "
                "without --resume")

    def _plan(self) -> dict:
        path = self.folder / _PLAN
        if not path.is_file():
            raise ScenarioError(self.nothing_to_resume_message())
        try:
            plan = json.loads(path.read_text())
            if not isinstance(plan.get("settings"), dict):
                raise ValueError("no settings")
        except (OSError, ValueError, AttributeError) as error:
            raise StoreError(f"{path}: not a readable plan ({error_detail(error)})"
                             ) from None
        return plan

    def save_trial(self, record: TrialRecord, table: np.ndarray, data: TrialData,
                   next_table: np.ndarray | None,
                   cycles: dict[str, np.ndarray] | None = None) -> None:
        """Stores one finished trial (atomically), with its cycles' timing
        (``LoopTiming.cycles``; the wire's)."""
        buffer = io.BytesIO()
        np.savez(buffer, record=np.array(json.dumps(record.as_summary())), table=table,
                 next_table=np.zeros((0, 0)) if next_table is None else next_table,
                 **{f"data/{name}": value for name, value in data.arrays().items()},
                 **{f"cycles/{name}": value for name, value in (cycles or {}).items()})
        atomic_write(self.folder / f"trial-{record.trial:04d}.npz", buffer.getvalue())
        self.cycles.append(dict(cycles or {}))

    @staticmethod
    def _read(path: Path):
        try:
            with np.load(path) as archive:
                record = TrialRecord.from_summary(json.loads(str(archive["record"])))
                data = TrialData(**{name.partition("/")[2]: archive[name]
                                    for name in archive.files if name.startswith("data/")})
                next_table = archive["next_table"]
                cycles = {name.partition("/")[2]: archive[name] for name in archive.files
                          if name.startswith("cycles/")}
                return (record, archive["table"], data,
                        next_table if next_table.size else None, cycles)
        except (OSError, EOFError, ValueError, KeyError, TypeError,
                zipfile.BadZipFile) as error:
            raise StoreError(f"{path}: not a readable trial ({error_detail(error)}); remove "
                             "it and the trials after it to resume from the one before"
                             ) from None

    def finish(self) -> None:
        """Removes the unfinished-run files (the run's results are written)."""
        shutil.rmtree(self.folder, ignore_errors=True)
