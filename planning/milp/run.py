"""One HiGHS run of a built model: options, MIP start, progress callback, outcome."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import highspy
import numpy as np

from planning.milp.builder import ModelBuilder
from planning.plan import PlanStatus


@dataclass(frozen=True)
class SolveProgress:
    """What a long solve reports: best plan so far (incumbent), proven bound and their gap."""

    elapsed_s: float
    incumbent: float | None
    bound: float | None
    gap: float | None
    event: str  # "incumbent" | "progress"


@dataclass
class RunResult:
    status: PlanStatus
    x: np.ndarray | None
    objective: float | None
    bound: float | None
    gap: float | None
    time_s: float
    first_feasible_s: float | None
    model_status: str
    nodes: int = 0  # branch-and-bound nodes: the work, free of the machine's load
    stopped: str | None = None  # why the caller stopped the search before its bound met the plan
    root_capped: bool = False  # stopped by ProbeCap.root_s before its first node

    def __post_init__(self) -> None:
        self.status = PlanStatus(self.status)


def _num(v: float) -> float | None:
    return None if v is None or not math.isfinite(v) or abs(v) >= 1e30 else float(v)


class QuietHighs(highspy.Highs):
    """A Highs that never writes to stdout. highspy 1.16 prints its banner from enableCallbacks(),
    which Highs.__init__ calls before any option can be set; silencing it there keeps stdout
    clean for `gcs ... > file` and for the CLI's own live line."""

    def enableCallbacks(self) -> None:  # noqa: N802 (highspy's name)
        self.setOptionValue("output_flag", False)
        self.setOptionValue("log_to_console", False)
        super().enableCallbacks()


MIN_RUN_S = 0.01  # below this a HiGHS run cannot even read the model: not started


@dataclass(frozen=True)
class ProbeCap:
    """How far one probe of a search may go without an answer. Nodes, not seconds: a node count
    gives the same answer on a loaded machine as on an idle one (HiGHS is deterministic for a given
    model and seed), where a 2 s cap turned the thesis's case 3 from a MILP win into a heuristic
    plan whenever the machine ran at half speed. Only the root, which may run long before its first
    node on a large model, is capped in seconds, with room for a slow machine: the thesis cases'
    roots take 0.6-1.1 s, a two-UAV polygon field's more than 20."""

    nodes: int
    root_s: float

    def describe(self) -> str:
        return f"{self.nodes} nodes ({self.root_s:g} s at the root)"


def run(builder: ModelBuilder, *, time_limit: float, mip_gap: float, start: np.ndarray | None = None,
        progress: Callable[[SolveProgress], None] | None = None, feasibility_only: bool = False,
        threads: int | None = None, clock_offset: float = 0.0,
        clock: Callable[[], float] = time.monotonic, sub_mip_heuristics: bool = True,
        restart: bool = True, cap: ProbeCap | None = None) -> RunResult:
    """Solve; times in progress reports and first_feasible_s are offset by `clock_offset` seconds.

    sub_mip_heuristics=False switches off HiGHS's RINS/RENS-type heuristics, which spend most of
    the root's time on these models and rarely beat a good MIP start (fig. 4.9: 3.9 s instead of 9.8 s).
    restart=False keeps HiGHS from restarting the search after the root's reductions fix a few
    binaries: on the small feasibility probes of min_time the second root costs more than it saves.
    cap: at most that many branch-and-bound nodes, and that long before the first.
    """
    if time_limit < MIN_RUN_S:
        return RunResult("no_solution", None, None, None, None, 0.0, None, "not started: no time left")
    h = QuietHighs()
    h.setOptionValue("time_limit", float(time_limit))
    h.setOptionValue("mip_rel_gap", float(mip_gap))
    h.setOptionValue("random_seed", 1)
    if threads:
        h.setOptionValue("threads", int(threads))
    if feasibility_only:
        h.setOptionValue("mip_max_improving_sols", 1)
    if not restart:
        h.setOptionValue("mip_allow_restart", False)
    if cap is not None:
        h.setOptionValue("mip_max_nodes", int(cap.nodes))
    if not sub_mip_heuristics:
        for name in ("rins", "rens", "root_reduced_cost", "zi_round", "shifting"):
            h.setOptionValue(f"mip_heuristic_run_{name}", False)
    builder.to_highs(h)
    if feasibility_only:
        n = builder.n_cols
        h.changeColsCost(n, np.arange(n, dtype=np.int32), np.zeros(n))
    t0 = clock() - clock_offset
    first: list[float] = []
    last_report = [0.0]
    root_capped: list[float] = []

    def on_incumbent(e: highspy.cb.HighsCallbackEvent) -> None:
        out = e.data_out
        if not first:
            first.append(clock() - t0)
        if progress:
            progress(SolveProgress(clock() - t0, _num(out.objective_function_value),
                                   _num(out.mip_dual_bound), _num(out.mip_gap), "incumbent"))

    def on_tick(e: highspy.cb.HighsCallbackEvent) -> None:
        now = clock() - t0
        if cap is not None and e.data_out.mip_node_count <= 0 and now - clock_offset > cap.root_s:
            e.data_in.user_interrupt = True
            root_capped.append(now)
            return
        if not progress or now - last_report[0] < 0.5:
            return
        last_report[0] = now
        out = e.data_out
        progress(SolveProgress(now, _num(out.mip_primal_bound), _num(out.mip_dual_bound), _num(out.mip_gap),
                               "progress"))

    h.cbMipImprovingSolution.subscribe(on_incumbent)
    if progress or cap is not None:
        h.cbMipInterrupt.subscribe(on_tick)
    if start is not None:
        sol = highspy.HighsSolution()
        sol.col_value = list(map(float, start))
        sol.value_valid = True
        h.setSolution(sol)
    h.run()
    elapsed = clock() - t0 - clock_offset
    ms = h.getModelStatus()
    info = h.getInfo()
    has_sol = info.primal_solution_status == 2  # kSolutionStatusFeasible
    x = np.array(h.getSolution().col_value) if has_sol else None
    obj = _num(info.objective_function_value) if has_sol else None
    bound = _num(info.mip_dual_bound)
    gap = _num(info.mip_gap) if has_sol else None
    if ms == highspy.HighsModelStatus.kOptimal:
        status = PlanStatus.OPTIMAL
        gap = gap if gap is not None else 0.0
    elif ms == highspy.HighsModelStatus.kInfeasible:
        status = PlanStatus.INFEASIBLE
    elif has_sol:
        status = PlanStatus.FEASIBLE
    elif ms in (highspy.HighsModelStatus.kTimeLimit, highspy.HighsModelStatus.kInterrupt,
                highspy.HighsModelStatus.kSolutionLimit):
        status = PlanStatus.NO_SOLUTION
    else:
        status = PlanStatus.ERROR
    if has_sol and not first:
        first.append(elapsed + clock_offset)
    return RunResult(status=status, x=x, objective=obj, bound=bound, gap=gap, time_s=elapsed,
                     first_feasible_s=first[0] if first else None, model_status=h.modelStatusToString(ms),
                     nodes=int(info.mip_node_count), root_capped=bool(root_capped) and not has_sol)
