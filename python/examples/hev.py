"""DPM's parallel-HEV example (``hev.m``, ``hev_main.m``) in numpy: the battery state of charge
over the Japanese 10-15 mode with the torque split as control, prescribed gears.

Each block below is one block of ``hev.m`` (as documented in the DPM notes of this project), on
the whole grid: ``x[0]`` (state of charge) has shape (61, 1), ``u[0]`` (torque split) (1, 21),
and ``w = (v, a, gear)`` are the stage's scalars. The cost is the fuel mass flow in kg/s (Ts = 1).
``data/jn1015.csv`` is DPM's cycle (``k, speed_m_per_s, acceleration_m_per_s2, gear``).

Run: ``python hev.py``.
"""

import pathlib
import time

import numpy as np

from lifedrive import dp

WE = np.array([112, 168, 224, 280, 336, 392, 447, 503], dtype=float)
TE0_TAB = np.array([22.24, 22.24, 22.47, 23.37, 24.65, 27.27, 29.85, 29.77])
ETA_E_TAB = np.array([0.423, 0.420, 0.446, 0.445, 0.446, 0.445, 0.440, 0.423])
TE_MAX_TAB = np.array([129, 163, 190, 194, 197, 199, 198, 196], dtype=float)
H_FUEL = 42.5e6
WM = np.arange(0.0, 601.0, 50.0)
TM_MAX_TAB = np.array([130, 130, 130, 110, 105, 95, 80, 70, 59, 50, 40, 32, 28], dtype=float)
TM = np.arange(0.0, 161.0, 10.0)
ETA_M_TAB = np.array([
    [50, 50, 50, 50, 50, 50, 50, 50, 50, 50, 50, 50, 50, 50, 50, 50, 50],
    [68, 70, 71, 71, 71, 71, 70, 70, 69, 69, 69, 68, 67, 67, 67, 67, 67],
    [68, 75, 80, 81, 81, 81, 81, 81, 81, 81, 80, 80, 79, 78, 77, 76, 76],
    [68, 77, 81, 85, 85, 85, 85, 85, 85, 84, 84, 83, 83, 82, 82, 80, 79],
    [68, 78, 82, 87, 88, 88, 88, 88, 88, 87, 87, 86, 86, 85, 84, 83, 83],
    [68, 78, 82, 88, 88, 89, 89, 89, 88, 88, 87, 85, 85, 84, 84, 84, 83],
    [69, 78, 83, 87, 88, 89, 89, 88, 87, 85, 85, 84, 84, 84, 84, 84, 83],
    [69, 73, 82, 86, 87, 88, 87, 86, 85, 84, 84, 84, 84, 84, 84, 84, 83],
    [69, 71, 80, 83, 85, 86, 85, 85, 84, 84, 84, 84, 84, 84, 83, 83, 83],
    [69, 69, 79, 82, 84, 84, 84, 84, 83, 83, 83, 83, 83, 83, 83, 82, 82],
    [69, 68, 75, 81, 82, 81, 81, 81, 81, 81, 81, 80, 80, 80, 80, 80, 80],
    [69, 68, 73, 80, 81, 80, 76, 76, 76, 76, 76, 76, 76, 76, 75, 75, 75],
    [69, 68, 71, 75, 75, 75, 75, 75, 75, 75, 75, 75, 74, 74, 74, 74, 74],
], dtype=float) / 100.0
SB = np.array([0.0, 0.2, 0.4, 0.6, 0.8, 1.0])
VOC_TAB = np.array([230, 240, 245, 250, 255, 257], dtype=float)
R_DIS_TAB = np.array([1.75, 0.60, 0.40, 0.30, 0.30, 0.30])
R_CHG_TAB = np.array([0.35, 0.50, 0.85, 1.00, 2.00, 5.00])
RATIOS = np.array([17, 9.6, 6.3, 4.6, 3.7, 3.5])


def lx(z, xs, ys):
    """Piecewise-linear interpolation with linear extrapolation (MATLAB's interp1 'extrap')."""
    i = np.clip(np.searchsorted(xs, z, side="right") - 1, 0, len(xs) - 2)
    return ys[i] + (z - xs[i]) * (ys[i + 1] - ys[i]) / (xs[i + 1] - xs[i])


def hev(k, x, u, w):
    """One stage of hev.m on the whole grid."""
    v, a, gear = w
    s, split = x[0], u[0]
    # Vehicle.
    w_wheel, dw_wheel = v / 0.3, a / 0.3
    t_wheel = (144.0 + 0.48 * v**2 + 1800.0 * a) * 0.3
    # Transmission.
    ratio = RATIOS[int(gear) - 1]
    wc, dwc = ratio * w_wheel, ratio * dw_wheel
    t_gear = t_wheel / (ratio * 0.95) if t_wheel > 0 else t_wheel * 0.95 / ratio
    # Torque split.
    t_e0 = 0.14 * dwc + np.interp(np.clip(wc, 112.0, 503.0), WE, TE0_TAB)
    t_m0 = 0.03 * dwc
    t_tot = t_e0 * (split != 1.0) + t_m0 + t_gear
    if wc > 0:
        t_e = (1.0 - split) * t_tot * (t_tot > 0)
        t_m = split * t_tot
    else:
        t_e = np.zeros_like(split)
        t_m = np.zeros_like(split)
    inf_split = ((t_e > 0) & (wc < 100.0)) | ((t_tot < 0) & (t_m > 0))
    # Engine.
    eta_e = lx(wc, WE, ETA_E_TAB)
    fuel = t_e * wc / (eta_e * H_FUEL)
    inf_engine = t_e > lx(wc, WE, TE_MAX_TAB)
    # Motor: bilinear efficiency, undefined (infeasible) outside the table.
    t_abs = np.abs(t_m)
    undefined = (t_abs > TM[-1]) | (wc > WM[-1])
    iw = int(np.clip(np.searchsorted(WM, wc, side="right") - 1, 0, len(WM) - 2))
    fw = np.clip((wc - WM[iw]) / (WM[iw + 1] - WM[iw]), 0.0, 1.0)
    it = np.clip(np.searchsorted(TM, t_abs, side="right") - 1, 0, len(TM) - 2)
    ft = np.clip((t_abs - TM[it]) / (TM[it + 1] - TM[it]), 0.0, 1.0)
    row = (1 - fw) * ETA_M_TAB[iw] + fw * ETA_M_TAB[iw + 1]
    eta_m = (1 - ft) * row[it] + ft * row[it + 1]
    if wc == 0:
        eta_m = np.ones_like(eta_m)
    t_m_max = lx(wc, WM, TM_MAX_TAB)
    inf_motor = undefined | ((t_m < 0) & (t_m < -t_m_max)) | ((t_m >= 0) & (t_m > t_m_max))
    p_m = np.where(t_m < 0, wc * t_m * eta_m, wc * t_m / eta_m)
    # Battery.
    voc = lx(s, SB, VOC_TAB)
    discharging = p_m > 0
    r = np.where(discharging, lx(s, SB, R_DIS_TAB), lx(s, SB, R_CHG_TAB))
    eta_c = np.where(discharging, 1.0, 0.9)
    disc = voc**2 - 4.0 * r * p_m
    current = eta_c * (voc - np.sqrt(np.maximum(disc, 0.0))) / (2.0 * r)  # real part, as DPM
    inf_battery = (disc < 0) | np.where(discharging, np.abs(current) > 100, np.abs(current) > 125)
    s_next = s - current / (6.0 * 3600.0)
    infeasible = inf_split | inf_engine | inf_motor | inf_battery
    return (s_next,), fuel + 0.0 * s, infeasible


def cycle():
    """DPM's JN1015 inputs: speed, acceleration, gear."""
    data = np.loadtxt(pathlib.Path(__file__).parent / "data" / "jn1015.csv", delimiter=",", skiprows=1)
    return data[:, 1], data[:, 2], data[:, 3]


# The final-constraint methods, as the Rust example (crates/dp/examples/dpm_hev) and
# `lifedrive.dp.hev_rust` name them, with the forward pass each simulates with
# ("dpm_preset_hard" is DPM's `none` with its interpolated policy, as in dpm.m).
FORWARD = {
    "level_set": "value",
    "level_set_strict": "value",
    "dpm_myinf": "value",
    "hard": "value",
    "dpm_preset_level_set": "value",
    "dpm_preset_hard": "interpolated_policy",
    "dpm_preset_hard_value": "value",
    "dpm_preset_boundary_line": "interpolated_policy",
    "dpm_preset_boundary_line_fixed": "interpolated_policy",
    "boundary_line_reachability": "value",
    "boundary_line_fixed": "value",
}


def problem(method="level_set", soc_points=61, split_points=21):
    """hev_main.m's grids; the final SOC in [0.55, 0.56] by the level set with renormalised
    corners (default) or strict, as a hard target with MyInf = 1000 or with true infinity, by
    the boundary line (inverted model or reachability, moving or fixed grid), or with DPM's
    preset (MyInf = 1000, terminal cost on the grid, DPM's level-set variant)."""
    target = ([0.55], [0.56])
    kw = {}
    if "boundary_line" in method:
        # DPM's Line: inverted model (Iter 5, Tol 1e-8) or reachability, moving or fixed grid.
        lines = "reachability" if method.endswith("reachability") else "inverted_model"
        fc = dp.FinalConstraint.boundary_line(
            *target, lines=lines, grid="fixed" if method.endswith("fixed") else "moving")
    elif "level_set" in method:
        fc = dp.level_set(*target)
    else:
        fc = dp.hard(*target)
    if method == "level_set":
        kw["renormalise"] = True
    elif method == "dpm_myinf":
        kw["infeasibility_penalty"] = 1000.0
    elif method.startswith("dpm_preset"):
        kw["infeasibility_penalty"] = 1000.0
        kw["preset"] = "dpm"
    elif method not in FORWARD:
        raise ValueError(f"method {method!r}: expected one of {sorted(FORWARD)}")
    return dp.Problem(
        [dp.Axis.uniform("soc", 0.4, 0.7, soc_points)],
        [dp.Axis.uniform("split", -1.0, 1.0, split_points)],
        final_constraint=fc,
        **kw,
    )


def main():
    v, a, g = cycle()
    for method, forward in FORWARD.items():
        t0 = time.perf_counter()
        res = dp.solve(hev, problem(method), horizon=len(v), x0=[0.55], inputs=[v, a, g],
                       forward=forward)
        dt = time.perf_counter() - t0
        if res.status != "solved":
            print(f"{method:10s} {res.status} from stage {res.status_stage} ({dt:.2f} s)")
            continue
        print(f"{method:10s} fuel {res.total_cost * 1e3:8.2f} g  final SOC {res.states[-1, 0]:.4f}  "
              f"({dt:.2f} s)")


if __name__ == "__main__":
    main()
