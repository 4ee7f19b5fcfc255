"""DPM's two-tank benchmark (``twostatesys.m``, Elbert, Ebbesen & Guzzella 2013) in numpy.

Two tanks drain as dx_i/dt = -x_i / 2 and are filled by a split inflow u1 u2 and u1 (1 - u2);
from x(0) = 0 both must end in [0.5, 1] after 2 s at least cost int (u1 + 0.1 |u2 - 0.5|) dt.
The analytic optimum is 2 ln 2 = 1.3863. Translated line by line from the .m file (exact
discretisation, as the Rust benchmark ``lifedrive_dp::benchmarks::TwoTanks``).

Run: ``python two_tanks.py [states] [controls]`` (default 51 21, DPM's grid).
"""

import sys
import time

import numpy as np

from lifedrive import dp

TS = 0.01
DECAY = np.exp(-0.5 * TS)
GAIN = 2.0 * (1.0 - DECAY)


def two_tanks(k, x, u, w):
    """One stage of the two-tank system on the whole grid."""
    x1_next = DECAY * x[0] + GAIN * u[0] * u[1]
    x2_next = DECAY * x[1] + GAIN * u[0] * (1.0 - u[1])
    cost = (u[0] + 0.1 * np.abs(u[1] - 0.5)) * TS
    return (x1_next, x2_next), cost, None


def problem(states=51, controls=21):
    """The benchmark's grid with the level-set target [0.5, 1]^2."""
    return dp.Problem(
        states=[dp.Axis.uniform("x1", 0.0, 1.0, states), dp.Axis.uniform("x2", 0.0, 1.0, states)],
        controls=[dp.Axis.uniform("u1", 0.0, 1.0, controls), dp.Axis.uniform("u2", 0.0, 1.0, controls)],
        final_constraint=dp.level_set([0.5, 0.5], [1.0, 1.0]),
    )


def main():
    states = int(sys.argv[1]) if len(sys.argv) > 1 else 51
    controls = int(sys.argv[2]) if len(sys.argv) > 2 else 21
    t0 = time.perf_counter()
    res = dp.solve(two_tanks, problem(states, controls), horizon=200, x0=[0.0, 0.0])
    t1 = time.perf_counter()
    print(f"numpy model: cost {res.total_cost:.6f} ({res.status}), {t1 - t0:.2f} s, "
          f"{res.python_calls} model calls")
    ref = dp.two_tanks_rust(states, controls, 200, TS, "level_set")
    t2 = time.perf_counter()
    print(f"Rust model:  cost {ref.total_cost:.6f} ({ref.status}), {t2 - t1:.2f} s")
    print(f"analytic optimum 2 ln 2 = {2 * np.log(2):.6f}")


if __name__ == "__main__":
    main()
