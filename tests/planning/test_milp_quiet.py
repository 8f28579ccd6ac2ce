import subprocess
import sys
import warnings

import numpy as np

from planning.milp.route_warm_start import _feasible


def test_highs_writes_nothing_to_stdout_not_even_its_banner():
    # the banner is printed once per process, so only a fresh interpreter shows whether it is silenced
    code = ("from planning.milp.run import QuietHighs\n"
            "h = QuietHighs()\n"
            "h.addVar(0.0, 1.0)\n"
            "h.changeColCost(0, 1.0)\n"
            "h.run()\n"
            "print(h.modelStatusToString(h.getModelStatus()))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    assert out.stdout.strip() == "Optimal"


def test_a_vanishing_velocity_change_gives_no_overflow_and_a_feasible_velocity():
    v = np.array([0.0, 5.2])
    w_des = v + np.array([1e-310, 0.0])  # subnormal offset: du / |offset| overflows
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        w = _feasible(v, w_des, 0.5, 5.0, 20.0)
    assert np.all(np.isfinite(w))
    assert np.hypot(*(w - v)) <= 0.5 and 5.0 <= np.hypot(*w) <= 20.0
