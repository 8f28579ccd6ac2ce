"""Optimal obstacle-free trajectories as a MILP on HiGHS (thesis ch. 3-4, 6), built as arrays."""

from planning.milp.options import Formulation
from planning.milp.run import SolveProgress
from planning.milp.solve import explain, solve

__all__ = ["Formulation", "SolveProgress", "explain", "solve"]
