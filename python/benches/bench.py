"""Speed of lifedrive from Python (docs/benchmarks.md, section "From Python").

1. The Speed4E DP over WLTC class 3b (beta_14) called from Python, against the same Rust
   ``Ems::dp`` timed inside Rust (``Ems.time_dp``): the binding's overhead.
2. DPM's two-tank benchmark as a vectorised numpy model (51^2 states x 21^2 controls x 200
   stages, level set), against the Rust model.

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

from lifedrive import cycles, dp, ems  # noqa: E402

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
    t0 = time.perf_counter()
    res = dp.solve(two_tanks.two_tanks, prob, horizon=200, x0=[0.0, 0.0])
    tt_med = time.perf_counter() - t0
    t0 = time.perf_counter()
    ref = dp.two_tanks_rust(51, 21, 200, two_tanks.TS, "level_set")
    ref_med = time.perf_counter() - t0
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
        f"| two-tank 51^2 x 21^2 x 200, level set: numpy model (`dp.solve`) vs the Rust model "
        f"| {tt_med:.2f} s | {ref_med:.2f} s | {tt_med / ref_med:.2f} |",
        "",
        f"Of the numpy two-tank's {tt_med:.2f} s, {res.python_seconds:.2f} s are spent in the Python "
        "model and converting its arrays; the rest is the engine reading the cached tables.",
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


def fmt(load):
    return " / ".join(f"{x:.2f}" for x in load)


def cpu():
    for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("model name"):
            return line.split(":", 1)[1].strip()
    return "unknown CPU"


if __name__ == "__main__":
    main()
