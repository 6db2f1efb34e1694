"""Time series recording and the per-case outputs: timeseries.csv and summary.json."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np


class Recorder:
    """Rows of named, unit-carrying columns, grown in blocks; time is the first column."""

    def __init__(self, names: list[str], units: list[str], capacity: int = 1024):
        self.names = ["time", *names]
        self.units = ["s", *units]
        self._data = np.empty((capacity, len(self.names)))
        self.rows = 0

    def add(self, t: float, values: np.ndarray) -> None:
        if self.rows == self._data.shape[0]:
            self._data = np.concatenate([self._data, np.empty_like(self._data)])
        self._data[self.rows, 0] = t
        self._data[self.rows, 1:] = values
        self.rows += 1

    @property
    def data(self) -> np.ndarray:
        return self._data[: self.rows]

    def column(self, name: str) -> np.ndarray:
        return self.data[:, self.names.index(name)]

    def has(self, name: str) -> bool:
        return name in self.names

    def write_csv(self, path: Path) -> Path:
        header = ",".join(f"{n} [{u}]" for n, u in zip(self.names, self.units))
        np.savetxt(path, self.data, delimiter=",", header=header, comments="", fmt="%.10g")
        return path


def read_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Columns of a timeseries.csv by variable name (units stripped from the header)."""
    path = Path(path)
    with path.open() as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {h.split(" [")[0]: data[:, i] for i, h in enumerate(header)}


def runs_of(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) indices of each run of consecutive samples where ``mask`` holds."""
    on = np.flatnonzero(mask)
    if not on.size:
        return []
    breaks = np.flatnonzero(np.diff(on) > 1)
    return [(int(a), int(b)) for a, b in zip(np.r_[on[0], on[breaks + 1]], np.r_[on[breaks], on[-1]])]


def intervals(t: np.ndarray, mask: np.ndarray, merge_gap: float = 0.0) -> list[list[float]]:
    """[start, end] times of the runs of samples where ``mask`` holds; runs apart by ``merge_gap`` (s) or
    less are joined into one."""
    out: list[list[float]] = []
    for first, last in runs_of(mask):
        if out and t[first] - out[-1][1] <= merge_gap:
            out[-1][1] = float(t[last])
        else:
            out.append([float(t[first]), float(t[last])])
    return out


def write_json(path: Path, summary: dict) -> Path:
    path.write_text(json.dumps(summary, indent=2, default=_plain) + "\n")
    return path


def _plain(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"cannot write {type(value).__name__} to JSON")
