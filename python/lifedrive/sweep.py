"""Design sweeps: a grid over design and study parameters run as independent jobs, the results
gathered into one table.

>>> from lifedrive import sweep                                              # doctest: +SKIP
>>> points = sweep.grid(sun_face_width_mm=[10.0, 11.177], mass_kg=[1900.0, 2100.0],
...                     cycle=["cycles/wltc_class3b.csv"], beta=sweep.PAPER_BETAS)  # doctest: +SKIP
>>> rows = sweep.run(points, "maps/speed4e", workers=2, out="sweep.csv")       # doctest: +SKIP

The parameters of a point (:data:`PARAMETERS`): the three design knobs ``sun_face_width_mm``,
``pinion_face_width_mm`` and ``mass_kg`` (``None``: as in the maps), the ``cycle`` (a FASTSim CSV
path; :func:`trip_set` gives a trip set's paths), the ``strategy`` (``"dp"`` or ``"mpc"``), the
fatigue weight ``beta``, and for MPC the ``predictor`` (as ``speed4e mpc --predictor``), ``m_p``
and ``m_c``. A job is one design on one cycle: its stage tables are built once and every study
point of it runs on them (the DP weights on one reused solver, as ``Ems.dp_sweep``), so the
jobs are independent and any pool runs them.

:func:`run` runs the jobs serially (``workers=1``), on a local process pool
(``concurrent.futures``, the default with all cores), or on a Ray cluster when given its
``address`` (``"local"`` starts a local Ray runtime for the call; needs
``pip install ./python[ray]``; do not start it from ``python/``, whose source package would
shadow the installed one on Ray's workers). ``threads`` sets the Rust threads of each job's
solves (default: 1 per worker when several workers run, all cores when serial); the results do
not depend on it, so the three give the same table to the last digit; rows come in the order of
the points. The local pool's workers are forked from a fresh server process that has imported
``lifedrive`` once (``forkserver``; ``spawn`` where that is not available), so a worker costs
no interpreter start-up, and each loads the maps once for all its jobs. The table is a list of dicts (:data:`RESULT_COLUMNS` after
the parameters, then ``error``; ``None`` for a non-finite number, an infinite life, as in the
CLI's JSON),
written as CSV (floats in their shortest exact form) or, for a ``.parquet``
path, as parquet where pyarrow is installed. A progress bar shows on stderr (tqdm where it is
installed, else one line).
"""

import csv
import itertools
import os
import sys

from . import cycles, ems
from .errors import LifedriveError

__all__ = [
    "PARAMETERS",
    "RESULT_COLUMNS",
    "PAPER_BETAS",
    "grid",
    "jobs",
    "run",
    "run_job",
    "trip_set",
    "write",
    "read_csv",
    "to_dataframe",
]

#: The parameters of a sweep point, with their defaults.
PARAMETERS = {
    "sun_face_width_mm": None,
    "pinion_face_width_mm": None,
    "mass_kg": None,
    "cycle": None,
    "strategy": "dp",
    "beta": None,
    "predictor": "exp-decay",
    "m_p": 9,
    "m_c": 1,
}

#: The result columns of every row, after the parameters (the keys of ``EmsResult.to_dict()``
#: that do not depend on the clock, flattened with ``.``).
RESULT_COLUMNS = (
    "cycle_name",
    "distance_km",
    "energy_kwh",
    "energy_kwh_per_100km",
    "damage_per_cycle.st1_sun",
    "damage_per_cycle.st2_pinion",
    "fatigue_life_km.st1_sun",
    "fatigue_life_km.st2_pinion",
    "service_life_km",
    "limiting_part",
    "limiting_mode",
    "shifts",
    "fatigue_deviation_sq",
    "fatigue_term",
    "damage_ratio",
    "objective_j",
    "overload_steps",
    "max_overload",
    "evaluations",
    "fallbacks",
    "conventions.miner",
    "conventions.static_convention",
    "conventions.flanks",
    "conventions.beta_scaling",
    "static_limits",
)

#: The 20 weights of the paper's eq. (20).
PAPER_BETAS = tuple(ems.paper_betas())

_DESIGN = ("sun_face_width_mm", "pinion_face_width_mm", "mass_kg")
_STUDY = ("strategy", "beta", "predictor", "m_p", "m_c")


def grid(**axes):
    """The cartesian product of the given parameter values, as a list of points (dicts with
    every key of :data:`PARAMETERS`; the first keyword varies slowest). A scalar is one value.
    ``cycle`` and ``beta`` are required."""
    unknown = set(axes) - set(PARAMETERS)
    if unknown:
        raise ValueError(f"unknown sweep parameters {sorted(unknown)}: expected {list(PARAMETERS)}")
    names = list(axes)
    values = []
    for name in names:
        v = axes[name]
        if isinstance(v, (str, bytes, os.PathLike)) or not hasattr(v, "__iter__"):
            v = [v]
        v = list(v)
        if not v:
            raise ValueError(f"`{name}` has no values")
        values.append(v)
    points = []
    for combo in itertools.product(*values):
        p = dict(PARAMETERS)
        p.update(zip(names, combo))
        points.append(_check(p))
    return points


def _check(p):
    if p["cycle"] is None:
        raise ValueError("a sweep point needs a `cycle` (a FASTSim CSV path)")
    if p["beta"] is None:
        raise ValueError("a sweep point needs a `beta`")
    if p["strategy"] not in ("dp", "mpc"):
        raise ValueError(f"`strategy` is {p['strategy']!r}: expected \"dp\" or \"mpc\"")
    p["cycle"] = os.fspath(p["cycle"])
    p["beta"] = float(p["beta"])
    return p


def trip_set(trips_dir, which):
    """The paths of the trips of one set (``"train"`` or ``"test"``) of ``trips_dir/SPLIT.tsv``,
    as ``cycle`` values of a sweep."""
    if which not in ("train", "test"):
        raise ValueError(f"the trip set is {which!r}: expected \"train\" or \"test\"")
    return [os.fspath(p) for p, s in ems.trip_split(trips_dir) if s == which]


def jobs(points):
    """The points grouped into jobs: one per design and cycle, in the order of first appearance,
    each a dict ``{"design": {...}, "cycle": path, "points": [(index, point), ...]}``."""
    out = {}
    for i, p in enumerate(points):
        key = tuple(p[k] for k in _DESIGN) + (p["cycle"],)
        job = out.setdefault(
            key, {"design": {k: p[k] for k in _DESIGN}, "cycle": p["cycle"], "points": []}
        )
        job["points"].append((i, p))
    return list(out.values())


# One loaded study per process and settings: a worker loads the maps once for all its jobs.
_STUDIES = {}


def _study(maps_dir, settings):
    key = (os.fspath(maps_dir), tuple(sorted(settings.items())))
    s = _STUDIES.get(key)
    if s is None:
        s = ems.Ems.load(maps_dir, **settings)
        _STUDIES[key] = s
    return s


def _flat(d, prefix=""):
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, prefix + k + "."))
        else:
            out[prefix + k] = v
    return out


def _row(point, result):
    # As in the CLI's JSON, a non-finite number (an infinite life) is None.
    d = _flat({k: v for k, v in result.to_dict().items() if k not in ("trajectory", "parts")})
    d["cycle_name"] = d.pop("cycle")
    row = dict(point)
    row.update((c, d.get(c)) for c in RESULT_COLUMNS)
    return row


def run_job(job, maps_dir, settings=None, trips_dir=None, on_error="raise"):
    """Runs one job (see :func:`jobs`) and returns ``[(index, row), ...]``. ``settings`` are
    :meth:`Ems.load` keywords (the conventions, ``threads``; ``threads`` defaults to 1 here). With
    ``on_error="record"`` a job that fails with a lifedrive error (a design that cannot follow
    the cycle) gives rows whose ``error`` column holds the message and whose results are
    ``None``."""
    if on_error not in ("raise", "record"):
        raise ValueError(f"`on_error` is {on_error!r}: expected \"raise\" or \"record\"")
    try:
        rows = _run_job(job, maps_dir, settings, trips_dir)
    except LifedriveError as e:
        if on_error == "raise":
            raise
        rows = [(i, dict(p, **{c: None for c in RESULT_COLUMNS}, error=str(e)))
                for i, p in job["points"]]
    else:
        for _, row in rows:
            row["error"] = None
    return rows


def _run_job(job, maps_dir, settings, trips_dir):
    settings = dict(settings or {})
    settings.setdefault("threads", 1)
    design = _study(maps_dir, settings)
    knobs = {k: v for k, v in job["design"].items() if v is not None}
    if knobs:
        design = design.with_knobs(**knobs)
    tables = design.stage_tables(cycles.load(job["cycle"]))
    out = []
    dp_points = [(i, p) for i, p in job["points"] if p["strategy"] == "dp"]
    if dp_points:
        results = design.dp_sweep(tables, [p["beta"] for _, p in dp_points])
        out.extend((i, _row(p, r)) for (i, p), r in zip(dp_points, results))
    for i, p in job["points"]:
        if p["strategy"] == "mpc":
            r = design.mpc(tables, p["beta"], prediction_horizon=p["m_p"], control_horizon=p["m_c"],
                           predictor=p["predictor"], trips_dir=trips_dir)
            out.append((i, _row(p, r)))
    return out


class _Progress:
    """tqdm where it is installed, else one line on stderr; nothing with ``enabled=False``."""

    def __init__(self, total, enabled):
        self.total, self.done, self.bar = total, 0, None
        self.enabled = enabled
        if enabled:
            try:
                from tqdm import tqdm
            except ImportError:
                self._line()
            else:
                self.bar = tqdm(total=total, unit="job", desc="sweep", file=sys.stderr)

    def _line(self):
        sys.stderr.write(f"\rsweep: {self.done}/{self.total} jobs")
        sys.stderr.flush()

    def update(self):
        self.done += 1
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.update(1)
        else:
            self._line()

    def close(self):
        if self.bar is not None:
            self.bar.close()
        elif self.enabled:
            sys.stderr.write("\n")


def run(points, maps_dir, *, settings=None, trips_dir=None, workers=None, address=None,
        threads=None, out=None, progress=True, on_error="raise"):
    """Runs the sweep over ``points`` (see :func:`grid`) on the maps of ``maps_dir`` and returns
    the table: one dict per point, in the order of the points, with the parameters and then
    :data:`RESULT_COLUMNS`.

    ``settings``: :meth:`Ems.load` keywords for every job (the fatigue conventions).
    ``trips_dir``: the ``SPLIT.tsv`` directory the ``markov`` and ``arx`` predictors are fitted
    on. ``workers``: processes of the local pool (``None``: all cores; ``1``: serial in this
    process). ``address``: a Ray cluster's address (``"auto"``, ``"ray://host:10001"``, or
    ``"local"`` for a local runtime) instead of the local pool. ``threads``: the Rust threads of
    each job's solves (``None``: 1 per worker when several workers run, on the pool or on Ray,
    so that the workers do not compete for the cores; all cores when serial; it overrides
    ``settings["threads"]``; the results do not depend on it). ``out``: write the table there
    (``.parquet`` needs pyarrow, anything else is CSV). ``progress``: show a progress bar.
    ``on_error``: ``"raise"`` (the first failing job's lifedrive error stops the sweep) or
    ``"record"`` (its rows carry the message in ``error``, see :func:`run_job`).
    """
    if on_error not in ("raise", "record"):
        raise ValueError(f"`on_error` is {on_error!r}: expected \"raise\" or \"record\"")
    points = [_check(dict(PARAMETERS, **p)) for p in points]
    maps_dir = os.fspath(maps_dir)
    trips_dir = None if trips_dir is None else os.fspath(trips_dir)
    if not os.path.isdir(maps_dir):
        raise FileNotFoundError(f"{maps_dir}: no such directory (the maps of the sweep)")
    for c in {p["cycle"] for p in points}:
        if not os.path.isfile(c):
            raise FileNotFoundError(f"{c}: no such cycle file")
    todo = jobs(points)
    serial = address is None and (workers == 1 or len(todo) <= 1)
    settings = dict(settings or {})
    if threads is not None:
        if not isinstance(threads, int) or isinstance(threads, bool) or threads < 1:
            raise ValueError(f"`threads` is {threads!r}: expected None or a positive integer")
        settings["threads"] = threads
    elif "threads" not in settings:
        # `None` is Ems.load's "all cores"; run_job's own default is 1.
        settings["threads"] = None if serial else 1
    args = (maps_dir, settings, trips_dir, on_error)
    bar = _Progress(len(todo), progress)
    try:
        if address is not None:
            done = _run_ray(todo, args, address, bar)
        elif serial:
            done = []
            for job in todo:
                done.extend(run_job(job, *args))
                bar.update()
        else:
            done = _run_pool(todo, args, workers, bar)
    finally:
        bar.close()
    rows = [row for _, row in sorted(done, key=lambda ir: ir[0])]
    if out is not None:
        write(rows, out)
    return rows


def _run_pool(todo, args, workers, bar):
    import concurrent.futures as cf
    import multiprocessing

    # Forking this process is not safe once its Rust thread pools run; a fork server is a fresh
    # process that has only imported lifedrive (not started any solve), so forking it is, and a
    # worker then starts in milliseconds instead of a new interpreter's import of numpy and
    # lifedrive (spawn, the fallback where there is no fork server).
    if "forkserver" in multiprocessing.get_all_start_methods():
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(["lifedrive.sweep"])
    else:
        ctx = multiprocessing.get_context("spawn")
    done = []
    with cf.ProcessPoolExecutor(max_workers=workers or os.cpu_count(), mp_context=ctx) as pool:
        futures = [pool.submit(run_job, job, *args) for job in todo]
        for f in cf.as_completed(futures):
            done.extend(f.result())
            bar.update()
    return done


def _run_ray(todo, args, address, bar):
    try:
        import ray
    except ImportError as e:
        raise ImportError(
            "a sweep on a Ray cluster needs Ray: pip install ./python[ray] (or pip install ray)"
        ) from e
    # Ray puts the driver's working directory first on its workers' sys.path: started from
    # python/, the source package (without its native module) would shadow the installed one.
    started = not ray.is_initialized()
    if started:
        if address == "local":
            ray.init()
        else:
            ray.init(address=address)
    try:
        remote = ray.remote(num_cpus=1)(run_job)
        pending = [remote.remote(job, *args) for job in todo]
        done = []
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for r in ready:
                done.extend(ray.get(r))
                bar.update()
    finally:
        # A local runtime this call started ends with it; a cluster connection is closed.
        if started:
            ray.shutdown()
    return done


def _columns(rows):
    cols = list(PARAMETERS) + list(RESULT_COLUMNS) + ["error"]
    for r in rows:
        for k in r:
            if k not in cols:
                cols.append(k)
    return cols


def write(rows, path):
    """Writes the table: parquet for a ``.parquet`` path (needs pyarrow), else CSV with every
    float in its shortest exact form (:func:`read_csv` reads it back to the same numbers)."""
    path = os.fspath(path)
    cols = _columns(rows)
    if path.endswith(".parquet"):
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError as e:
            raise ImportError("writing parquet needs pyarrow (pip install pyarrow)") from e
        pq.write_table(pa.table({c: [r.get(c) for r in rows] for c in cols}), path)
        return
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for r in rows:
            w.writerow(["" if r.get(c) is None else repr(r[c]) if isinstance(r[c], float) else r[c]
                        for c in cols])


def read_csv(path):
    """Reads a table :func:`write` wrote as CSV: numbers as ``int`` or ``float``, empty cells as
    ``None``."""

    def value(s):
        if s == "":
            return None
        for kind in (int, float):
            try:
                return kind(s)
            except ValueError:
                pass
        return s

    with open(path, newline="") as f:
        return [{k: value(v) for k, v in r.items()} for r in csv.DictReader(f)]


def to_dataframe(rows):
    """The table as a pandas DataFrame (needs pandas)."""
    import pandas as pd

    return pd.DataFrame(rows, columns=_columns(rows))
