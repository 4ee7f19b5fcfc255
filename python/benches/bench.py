"""Speed of lifedrive from Python (docs/benchmarks.md, section "From Python").

1. The Speed4E DP over WLTC class 3b (beta_14) called from Python, against the same Rust
   ``Ems::dp`` timed inside Rust (``Ems.time_dp``): the binding's overhead.
2. DPM's two-tank benchmark as a vectorised numpy model (51^2 states x 21^2 controls x 200
   stages, level set), against the Rust model, wall and CPU time.
3. A design sweep (``lifedrive.sweep``): 200 designs (sun x pinion face widths) x 4 cycles x the
   20 weights of eq. (20), DP, on 2 local workers; and its scaling, 1 against 2 workers, on the
   first 20 designs. ``SWEEP_DESIGNS=n`` runs n designs instead of 200.

Run after ``pip install ./python`` (a release build): ``python python/benches/bench.py``;
``--write`` replaces the section of docs/benchmarks.md between its markers.
"""

import os
import pathlib
import statistics
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "python" / "examples"))

import two_tanks  # noqa: E402

from lifedrive import cycles, dp, ems, sweep  # noqa: E402

START = "<!-- python-bench:start -->"
END = "<!-- python-bench:end -->"


def main():
    repeats = int(os.environ.get("REPEATS", "15"))
    load_before = os.getloadavg()
    study = ems.Ems.load(ROOT / "maps" / "speed4e")
    tables = study.stage_tables(cycles.load(ROOT / "cycles" / "wltc_class3b.csv"))
    beta = ems.paper_beta(14)
    study.dp(tables, beta)  # warm-up
    py_times, rust_times = [], []
    for _ in range(repeats):  # interleaved, so that both see the same load
        t0 = time.perf_counter()
        study.dp(tables, beta)
        py_times.append(time.perf_counter() - t0)
        rust_times.append(study.time_dp(tables, beta, 1)[0])
    py_med, rust_med = statistics.median(py_times), statistics.median(rust_times)
    py_min, rust_min = min(py_times), min(rust_times)

    prob = two_tanks.problem(51, 21)
    t0, c0 = time.perf_counter(), time.process_time()
    res = dp.solve(two_tanks.two_tanks, prob, horizon=200, x0=[0.0, 0.0])
    tt_med, tt_cpu = time.perf_counter() - t0, time.process_time() - c0
    t0, c0 = time.perf_counter(), time.process_time()
    ref = dp.two_tanks_rust(51, 21, 200, two_tanks.TS, "level_set")
    ref_med, ref_cpu = time.perf_counter() - t0, time.process_time() - c0
    load_mid = os.getloadavg()

    designs = int(os.environ.get("SWEEP_DESIGNS", "200"))
    sw = sweep_timing(designs)
    load_after = os.getloadavg()

    lines = [
        START,
        "## From Python",
        "",
        "Written by `python python/benches/bench.py --write` (the `lifedrive` package installed with "
        "`pip install ./python`, a release build), not by `cargo xtask bench-horizon`. The DP: "
        f"{repeats} Python calls interleaved with {repeats} Rust calls, min and median; the "
        "two-tank: one solve each.",
        "",
        "| what | Python | Rust | ratio |",
        "|---|---:|---:|---:|",
        f"| Speed4E DP over WLTC class 3b, beta_14 (`Ems.dp` from Python vs `Ems::dp` timed in Rust), min "
        f"| {py_min * 1e3:.2f} ms | {rust_min * 1e3:.2f} ms | {py_min / rust_min:.3f} |",
        f"| same, median "
        f"| {py_med * 1e3:.2f} ms | {rust_med * 1e3:.2f} ms | {py_med / rust_med:.3f} |",
        f"| two-tank 51^2 x 21^2 x 200, level set: numpy model (`dp.solve`) vs the Rust model, wall "
        f"| {tt_med:.2f} s | {ref_med:.2f} s | {tt_med / ref_med:.2f} |",
        f"| same, CPU time (both threads) "
        f"| {tt_cpu:.2f} s | {ref_cpu:.2f} s | {tt_cpu / ref_cpu:.2f} |",
        "",
        f"Of the numpy two-tank's {tt_med:.2f} s, {res.python_seconds:.2f} s are spent in the Python "
        "model and converting its arrays (200 calls on the whole 2601 x 441 grid, on a prefetch "
        "thread that overlaps the engine's work on the stage before; 199 at one state), wall "
        "time of that thread; the engine reads the cached tables in place (a fresh numpy output "
        "is not copied; one node lookup per state node, remembered over its controls). Load "
        "average (1 min) "
        f"{load_before[0]:.2f} before, {load_mid[0]:.2f} after the two-tank runs. The issue's "
        "target, under 5 s, is a wall time on a quiet 2-core machine; at a load far above the "
        f"core count the CPU time is the steadier figure: {tt_cpu:.1f} s for both threads "
        f"together bounds a quiet wall time between {tt_cpu / 2:.1f} s (all of it parallel) "
        f"and {tt_cpu:.1f} s.",
        "",
        f"Design sweep (`lifedrive.sweep.run`, DP at the 20 weights of eq. (20), each job one design "
        f"on one cycle, its tables built once): {sw['designs']} designs (sun x pinion face widths) "
        f"x 4 cycles ({', '.join(sw['cycles'])}) x 20 betas = {sw['points']} points in "
        f"{sw['jobs']} jobs ({sw['failed_jobs']} of them a design that cannot follow its cycle, "
        "the pinion past its static strength, recorded as such): "
        f"**{sw['seconds']:.1f} s on 2 local workers** "
        f"({sw['seconds'] / sw['points'] * 1e3:.2f} ms per point). Scaling on the first "
        f"{sw['scaling_designs']} designs ({sw['scaling_points']} points): "
        f"{sw['one']:.1f} s on 1 worker (serial, one Rust thread, {sw['one_cpu']:.1f} s CPU), "
        f"{sw['two']:.1f} s on 2 workers (one Rust thread each, the default with several "
        f"workers), {sw['one'] / sw['two']:.2f}x; the tables are equal to the last digit either "
        f"way ({'checked' if sw['equal'] else 'NOT EQUAL'}). Each job runs on one thread and the "
        "pool runs two at a time (a job sends only its parameters and gets its rows back), so "
        "the scaling is that of the CPU the machine gives: under Linux's autogroup scheduling "
        f"(on here: {autogroup()}) all processes of one session share one slice of a loaded "
        "machine, and a second worker gets no more CPU when the load is far above the core "
        "count (the 1.01x of an earlier run at load 17 was that, not a serialisation).",
        "",
        f"The numpy two-tank costs {res.total_cost:.6f} (Rust model {ref.total_cost:.6f}, analytic "
        f"2 ln 2 = 1.386294) with {res.python_calls} model calls (one per backward stage on the "
        "whole grid, one per forward stage at the actual state); DPM needs 76-138 s under Octave "
        "for the same problem.",
        "",
        "On a machine loaded well above its core count the spread between calls is larger than "
        "the binding's overhead (compare the load below); rerun on a quiet machine before "
        "drawing conclusions.",
        "",
        f"Machine: {cpu()}, {os.cpu_count()} logical cores, shared with other builds; load average "
        f"(1 / 5 / 15 min) {fmt(load_before)} before, {fmt(load_after)} after.",
        END,
    ]
    text = "\n".join(lines)
    print(text)
    if "--write" in sys.argv:
        page = ROOT / "docs" / "benchmarks.md"
        body = page.read_text()
        if START in body:
            head, rest = body.split(START, 1)
            tail = rest.split(END, 1)[1]
            body = head + text + tail
        else:
            body = body.rstrip("\n") + "\n\n" + text + "\n"
        page.write_text(body)


def sweep_timing(designs):
    """The sweep over `designs` designs x 4 cycles x 20 betas on 2 workers, and 1 against 2
    workers on at most 20 designs."""
    import itertools

    import numpy as np

    cyc = ["wltc_class3b", "nedc", "udds", "us06"]
    paths = [str(ROOT / "cycles" / f"{c}.csv") for c in cyc]
    sun = np.linspace(9.0, 13.0, 10)
    pinion = np.linspace(5.0, 8.0, 20)
    pairs = list(itertools.product(sun, pinion))[:designs]

    def pts(pairs):
        out = []
        for s, p in pairs:
            out += sweep.grid(sun_face_width_mm=float(s), pinion_face_width_mm=float(p), cycle=paths,
                              beta=sweep.PAPER_BETAS)
        return out

    maps = ROOT / "maps" / "speed4e"
    every = pts(pairs)
    t0 = time.perf_counter()
    rows = sweep.run(every, maps, workers=2, progress=False, on_error="record")
    seconds = time.perf_counter() - t0
    failed = {(r["sun_face_width_mm"], r["pinion_face_width_mm"], r["cycle"]) for r in rows if r["error"]}
    few = pts(pairs[:20])
    t0, c0 = time.perf_counter(), time.process_time()
    serial = sweep.run(few, maps, workers=1, threads=1, progress=False, on_error="record")
    one, one_cpu = time.perf_counter() - t0, time.process_time() - c0
    t0 = time.perf_counter()
    pooled = sweep.run(few, maps, workers=2, progress=False, on_error="record")
    two = time.perf_counter() - t0
    return {
        "designs": len(pairs), "cycles": cyc, "points": len(every), "jobs": len(sweep.jobs(every)),
        "seconds": seconds, "scaling_designs": min(20, len(pairs)), "scaling_points": len(few),
        "one": one, "one_cpu": one_cpu, "two": two, "equal": serial == pooled,
        "failed_jobs": len(failed),
    }


def autogroup():
    try:
        return "sched_autogroup_enabled = " + pathlib.Path(
            "/proc/sys/kernel/sched_autogroup_enabled").read_text().strip()
    except OSError:
        return "unknown"


def fmt(load):
    return " / ".join(f"{x:.2f}" for x in load)


def cpu():
    for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("model name"):
            return line.split(":", 1)[1].strip()
    return "unknown CPU"


if __name__ == "__main__":
    main()
