"""The candidate table (paper table 1): facesets down, skeleton elements across; an entry 1
means "may be connected". Every pass leaves a snapshot, so the table can be inspected after
the overlapping, grouping and connection tests and after splitting.

Rows are facesets; a split resets the original row to 0 and appends one row per piece (the
paper's "the number of facesets grows").
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Pass:
    """A snapshot of the table after one test."""

    name: str
    rows: list[str]
    table: np.ndarray  # (rows, elements) uint8
    note: str = ""


@dataclass
class CandidateTable:
    """The table and its history of passes."""

    elements: list[str]
    rows: list[str]
    table: np.ndarray
    history: list[Pass] = field(default_factory=list)

    @classmethod
    def empty(cls, rows: list[str], elements: list[str]) -> CandidateTable:
        return cls(list(elements), list(rows), np.zeros((len(rows), len(elements)), np.uint8))

    def snapshot(self, name: str, note: str = "") -> None:
        self.history.append(Pass(name, list(self.rows), self.table.copy(), note))

    def add_row(self, name: str, element: int) -> int:
        """Append a row connected to one element (a split piece); returns its index."""
        row = np.zeros((1, len(self.elements)), np.uint8)
        row[0, element] = 1
        self.table = np.vstack([self.table, row])
        self.rows.append(name)
        return len(self.rows) - 1

    def reset_row(self, i: int) -> None:
        self.table[i] = 0

    def row_elements(self, i: int) -> np.ndarray:
        return np.nonzero(self.table[i])[0]

    def column_rows(self, j: int) -> np.ndarray:
        return np.nonzero(self.table[:, j])[0]

    # -- reports ------------------------------------------------------------------------------
    @staticmethod
    def render(p: Pass, elements: list[str], max_width: int = 0) -> str:
        """A person-readable table: one line per row, the connected elements by name."""
        lines = [f"== {p.name} ==" + (f"  ({p.note})" if p.note else "")]
        width = max([len(r) for r in p.rows] + [8])
        for name, row in zip(p.rows, p.table, strict=True):
            conn = [elements[j] for j in np.nonzero(row)[0]]
            text = ", ".join(conn) if conn else "-"
            lines.append(f"  {name:<{width}}  {len(conn):>2}  {text}")
        per_col = p.table.sum(axis=0)
        busy = [f"{elements[j]}:{int(per_col[j])}" for j in np.argsort(-per_col) if per_col[j] > 1]
        if busy:
            lines.append("  elements on several rows: " + ", ".join(busy))
        return "\n".join(lines)

    def to_json(self) -> dict:
        return {
            "elements": self.elements,
            "passes": [
                {
                    "name": p.name,
                    "note": p.note,
                    "rows": p.rows,
                    "entries": [np.nonzero(r)[0].tolist() for r in p.table],
                }
                for p in self.history
            ],
        }
