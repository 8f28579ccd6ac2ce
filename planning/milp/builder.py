"""Columns and rows gathered in plain arrays, handed to HiGHS in bulk (no modelling layer).

Each row is tagged with the constraint family it belongs to, so that infeasibility can be traced
to a family by freeing that family's rows.
"""

from __future__ import annotations

from collections import defaultdict

import highspy
import numpy as np

INF = highspy.kHighsInf


class ModelBuilder:
    def __init__(self) -> None:
        self.lb: list[float] = []
        self.ub: list[float] = []
        self.cost: list[float] = []
        self.integer: list[int] = []
        self.col_family: dict[str, list[int]] = defaultdict(list)
        self.row_lo: list[float] = []
        self.row_hi: list[float] = []
        self.row_start: list[int] = [0]
        self.row_idx: list[int] = []
        self.row_val: list[float] = []
        self.row_family: dict[str, list[int]] = defaultdict(list)

    def with_own_bounds(self) -> ModelBuilder:
        """A copy that shares the rows, costs and integrality but has its own column bounds, so that
        binaries can be fixed for one run (warm starts, dives, polishes) without touching the model."""
        out = ModelBuilder.__new__(ModelBuilder)
        out.__dict__.update(self.__dict__)
        out.lb = list(self.lb)
        out.ub = list(self.ub)
        return out

    @property
    def n_cols(self) -> int:
        return len(self.lb)

    @property
    def n_rows(self) -> int:
        return len(self.row_lo)

    def var(self, lb: float, ub: float, cost: float = 0.0, *, binary: bool = False, family: str = "") -> int:
        j = len(self.lb)
        self.lb.append(0.0 if binary else lb)
        self.ub.append(1.0 if binary else ub)
        self.cost.append(cost)
        if binary:
            self.integer.append(j)
            self.col_family[family or "binary"].append(j)
        return j

    def binary(self, family: str) -> int:
        return self.var(0.0, 1.0, binary=True, family=family)

    def row(self, idx: list[int], val: list[float], lo: float, hi: float, family: str) -> int:
        """Add lo <= sum(val * x[idx]) <= hi; duplicate columns are summed."""
        if len(set(idx)) != len(idx):
            acc: dict[int, float] = {}
            for i, v in zip(idx, val, strict=True):
                acc[i] = acc.get(i, 0.0) + v
            idx, val = list(acc), list(acc.values())
        r = len(self.row_lo)
        self.row_lo.append(lo)
        self.row_hi.append(hi)
        self.row_idx.extend(idx)
        self.row_val.extend(val)
        self.row_start.append(len(self.row_idx))
        self.row_family[family].append(r)
        return r

    def le(self, idx: list[int], val: list[float], hi: float, family: str) -> int:
        return self.row(idx, val, -INF, hi, family)

    def ge(self, idx: list[int], val: list[float], lo: float, family: str) -> int:
        return self.row(idx, val, lo, INF, family)

    def eq(self, idx: list[int], val: list[float], rhs: float, family: str) -> int:
        return self.row(idx, val, rhs, rhs, family)

    def to_highs(self, h: highspy.Highs) -> None:
        n = self.n_cols
        h.addVars(n, np.array(self.lb, dtype=np.float64), np.array(self.ub, dtype=np.float64))
        h.changeColsCost(n, np.arange(n, dtype=np.int32), np.array(self.cost, dtype=np.float64))
        if self.n_rows:
            h.addRows(
                self.n_rows,
                np.array(self.row_lo, dtype=np.float64),
                np.array(self.row_hi, dtype=np.float64),
                len(self.row_idx),
                np.array(self.row_start[:-1], dtype=np.int32),
                np.array(self.row_idx, dtype=np.int32),
                np.array(self.row_val, dtype=np.float64),
            )
        if self.integer:
            idx = np.array(self.integer, dtype=np.int32)
            h.changeColsIntegrality(len(idx), idx, np.full(len(idx), highspy.HighsVarType.kInteger))
