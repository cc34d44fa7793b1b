"""Files written into run directories: JSON (non-finite -> null), CSV, atomic replace."""

from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path

import numpy as np


def jsonable(x):
    """Python scalars / lists for JSON; NaN and inf become None (null): they do not exist."""
    if isinstance(x, dict):
        return {k: jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.floating, float)):
        v = float(x)
        return v if math.isfinite(v) else None
    return x


def atomic_write_text(path: str | Path, text: str) -> None:
    p = Path(path)
    tmp = p.with_name(p.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, p)


def write_json(path: str | Path, data) -> None:
    atomic_write_text(path, json.dumps(jsonable(data), indent=1))


def write_csv(path: str | Path, columns: dict[str, np.ndarray], *, fmt: str = "%.10g") -> None:
    """Columns of equal length -> CSV with a header row."""
    names = list(columns)
    rows = np.column_stack([np.asarray(columns[n], dtype=np.float64) for n in names])
    p = Path(path)
    tmp = p.with_name(p.name + ".tmp")
    with open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        for row in rows:
            w.writerow([fmt % v for v in row])
    os.replace(tmp, p)


def read_csv(path: str | Path) -> dict[str, np.ndarray]:
    with open(path, newline="") as fh:
        r = csv.reader(fh)
        names = next(r)
        data = np.asarray([[float(v) for v in row] for row in r], dtype=np.float64)
    data = data.reshape(-1, len(names))
    return {n: data[:, i] for i, n in enumerate(names)}
