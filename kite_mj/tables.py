"""Numeric CSV tables (the polar, recorded wind): '#' comments, an optional header row."""

from __future__ import annotations

import csv
import pathlib

import numpy as np


def read_numeric_csv(path: pathlib.Path, what: str, columns: tuple[str, ...], optional: int = 0) -> np.ndarray:
    """(rows, len(columns)) float array; the last `optional` columns may be
    missing from every row and are then zero. Raises ValueError naming the
    file and the columns expected."""
    path = pathlib.Path(path)
    need = len(columns) - optional
    expect = ", ".join(columns[:need]) + "".join(f"[, {c}]" for c in columns[need:])
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = [r for r in csv.reader(f) if r and r[0].strip() and not r[0].lstrip().startswith("#")]
    except (OSError, UnicodeDecodeError) as err:
        raise ValueError(f"cannot read {what} {path}: {getattr(err, 'strerror', None) or err}") from None
    if rows and not _is_number(rows[0][0]):
        rows = rows[1:]  # the column names
    try:
        data = [[float(v) for v in r[:len(columns)]] for r in rows]
    except ValueError:
        raise ValueError(f"cannot read {what} {path}: every row must be numbers: {expect}") from None
    if not data or any(len(r) < need for r in data):
        raise ValueError(f"cannot read {what} {path}: needs rows of {expect}")
    widths = [len(r) for r in data]
    if len(set(widths)) > 1:  # an optional column missing from some rows only would read as 0
        k = next(i for i, w in enumerate(widths) if w != widths[0])
        raise ValueError(f"cannot read {what} {path}: data row {k + 1} has {widths[k]} values, the first "
                         f"{widths[0]}: every row needs the same columns ({expect})")
    return np.array([r + [0.0] * (len(columns) - len(r)) for r in data], dtype=float)


def _is_number(text: str) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return False
