"""Type stubs of the native module lifedrive._lifedrive (re-exported by the submodules)."""

from os import PathLike
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

__version__: str

_Path = Union[str, PathLike]
_F64 = NDArray[np.float64]

# ----- lifedrive.cycles -------------------------------------------------------------------

class Cycle:
    """A validated drive cycle: uniform time from 0, speeds in m/s, grades (rise over run)."""

    @staticmethod
    def load(path: _Path) -> "Cycle":
        """Reads a FASTSim CSV cycle; the name is the file stem."""
    @staticmethod
    def from_arrays(
        speed_m_s: ArrayLike, grade: Optional[ArrayLike] = None, step_s: float = 1.0, name: str = "cycle"
    ) -> "Cycle":
        """Builds a cycle sampled every ``step_s`` seconds from t = 0; grade defaults to zeros."""
    def save(self, path: _Path) -> None:
        """Writes FASTSim CSV (``time_seconds,speed_meters_per_second,grade``), exactly."""
    @property
    def name(self) -> str:
        """The cycle's name."""
    @property
    def time_s(self) -> _F64:
        """Sample times, s."""
    @property
    def speed_m_s(self) -> _F64:
        """Speeds, m/s."""
    @property
    def grade(self) -> _F64:
        """Grades (rise over run)."""
    @property
    def step_s(self) -> float:
        """Sample step, s."""
    @property
    def duration_s(self) -> float:
        """Duration, s."""
    @property
    def distance_m(self) -> float:
        """Distance, m."""
    def steps(self) -> Dict[str, _F64]:
        """The steps as the controller measures them: ``duration_s``, ``speed_m_s`` (mean),
        ``acceleration_m_s2``, ``distance_m``, ``grade`` (mean), ``len(cycle) - 1`` each."""
    def __len__(self) -> int: ...

# ----- lifedrive.fatigue ------------------------------------------------------------------

_FloatOrArray = Union[float, ArrayLike]

class WoehlerCurve:
    """A two-slope S-N curve ``N(S)``: slope ``k_1`` above the knee, ``k_2`` below."""

    def __init__(
        self,
        k_1: float,
        nd_cycles: float,
        sd_mpa: float,
        miner: str = "elementary",
        k_2: Optional[float] = None,
        long_life_slope: Optional[float] = None,
        static_limit_mpa: Optional[float] = None,
    ) -> None:
        """``miner``: ``original``, ``elementary``, ``haibach`` or ``iso_long_life``."""
    @property
    def k_1(self) -> float:
        """Slope above the knee."""
    @property
    def k_2(self) -> float:
        """Slope below the knee (infinity: no damage below it)."""
    @property
    def nd_cycles(self) -> float:
        """Cycles at the knee."""
    @property
    def sd_mpa(self) -> float:
        """Stress at the knee, N/mm^2."""
    @property
    def static_limit_mpa(self) -> float:
        """Static limit, N/mm^2."""
    def cycles(self, stress_mpa: _FloatOrArray) -> Any:
        """Cycles to failure at a stress (float or array, same shape out); a NaN, infinite or
        negative stress raises ``InputError`` naming its index."""
    def stress_mpa(self, n_cycles: _FloatOrArray) -> Any:
        """Stress at a number of cycles (float or array); bad counts raise as ``cycles``."""
    def damage_per_cycle(self, stress_mpa: _FloatOrArray) -> Any:
        """``1 / N(S)`` (float or array); bad stresses raise as ``cycles``."""
    def damage(self, stress_mpa: ArrayLike, cycles: ArrayLike) -> float:
        """Miner damage ``sum n_i / N(S_i)`` of a collective; a NaN, infinite or negative
        stress or cycle count raises ``InputError`` naming the class (``class 1: ...``)."""
    def life(self, stress_mpa: ArrayLike, cycles: ArrayLike, history_length: float) -> float:
        """Fatigue life ``history_length / D`` of a collective."""
    def is_overload(self, stress_mpa: float) -> bool:
        """Whether a stress exceeds the static limit."""

def fatigue_life(history_length: float, damage: float) -> float:
    """``history_length / damage`` (infinite for no damage)."""

def service_life(lives: Dict[str, float]) -> Tuple[str, float]:
    """The limiting part and its life: the minimum over ``lives``."""

class GearPart:
    """One gear of a mesh from its RON specification."""

    @staticmethod
    def load(path: _Path) -> "GearPart":
        """Reads and validates a gear part from a RON file."""
    @staticmethod
    def from_ron(text: str, source: str = "<string>") -> "GearPart":
        """Parses a gear part from RON text."""
    def with_face_width(self, face_width_mm: float) -> "GearPart":
        """The same part with another face width, mm."""
    @property
    def name(self) -> str:
        """The part's name."""
    @property
    def has_bending(self) -> bool:
        """Whether tooth-root bending is modelled."""
    @property
    def knee_torque_nm(self) -> float:
        """Input torque at the pitting knee, N m."""
    @property
    def static_torque_nm(self) -> float:
        """Input torque at the pitting static limit, N m."""
    @property
    def pitting_curve(self) -> WoehlerCurve:
        """The pitting Woehler curve."""
    def contact_stress_mpa(self, torque_nm: _FloatOrArray) -> Any:
        """Flank contact stress ``sigma_H``, N/mm^2 (float or array)."""
    def root_stress_mpa(self, torque_nm: _FloatOrArray) -> Optional[Any]:
        """Tooth-root stress ``sigma_F``, N/mm^2, or None without a bending model."""
    def damage(self, torque_nm: ArrayLike, speed_rad_s: ArrayLike, dt_s: ArrayLike) -> Dict[str, Any]:
        """Damage of a load history per mode and flank."""

# ----- lifedrive.dp -----------------------------------------------------------------------

class Axis:
    """One state or control axis."""

    @staticmethod
    def uniform(name: str, lo: float, hi: float, n: int) -> "Axis":
        """``n`` equidistant points from ``lo`` to ``hi``."""
    @staticmethod
    def grid(name: str, points: ArrayLike) -> "Axis":
        """Strictly increasing points."""
    @staticmethod
    def categorical(name: str, values: ArrayLike) -> "Axis":
        """Exact values, never interpolated."""
    @property
    def name(self) -> str:
        """The axis' name."""
    @property
    def points(self) -> _F64:
        """The axis' points."""
    def __len__(self) -> int: ...

class FinalConstraint:
    """A final-state constraint on a target box."""

    @staticmethod
    def hard(lo: ArrayLike, hi: ArrayLike) -> "FinalConstraint":
        """Final states outside ``[lo, hi]`` are infeasible."""
    @staticmethod
    def penalty(lo: ArrayLike, hi: ArrayLike, weights: ArrayLike) -> "FinalConstraint":
        """A linear penalty outside ``[lo, hi]``."""
    @staticmethod
    def level_set(lo: ArrayLike, hi: ArrayLike) -> "FinalConstraint":
        """The level-set method for ``[lo, hi]``."""
    @staticmethod
    def boundary_line(
        lo: ArrayLike,
        hi: ArrayLike,
        *,
        lines: str = "inverted_model",
        tolerance: Optional[float] = None,
        max_iterations: Optional[int] = None,
        grid: str = "moving",
    ) -> "FinalConstraint":
        """The boundary-line method for one state: ``lines`` ``"inverted_model"`` (DPM's, default
        ``tolerance`` 1e-8, ``max_iterations`` 5) or ``"reachability"`` (1e-8, 40); ``grid``
        ``"moving"`` (DPM's default) or ``"fixed"``."""

class Problem:
    """States, controls, final constraint and settings."""

    def __init__(
        self,
        states: Sequence[Axis],
        controls: Sequence[Axis],
        final_constraint: Optional[FinalConstraint] = None,
        *,
        infeasibility_penalty: Optional[float] = None,
        renormalise: bool = False,
        storage: str = "full",
        threads: Optional[int] = None,
        preset: Optional[str] = None,
        terminal: Optional[str] = None,
        level_set_variant: Optional[str] = None,
        target_tolerance: Optional[float] = None,
        max_memory_bytes: Optional[int] = None,
    ) -> None:
        """Validates the problem once (``preset="dpm"``: DPM's settings with
        ``infeasibility_penalty`` as MyInf; ``terminal`` ``"exact"``/``"grid_table"``,
        ``level_set_variant`` ``"reachable"``/``"dpm"``; ``target_tolerance``: how far outside a
        hard or level-set target a final state still counts as inside, default 1e-9;
        ``max_memory_bytes``: the solver's allocation limit, default 8 GiB)."""
    @property
    def state_nodes(self) -> int:
        """Number of state nodes."""
    @property
    def control_count(self) -> int:
        """Number of controls."""
    @property
    def states(self) -> List[Axis]:
        """The state axes."""
    @property
    def controls(self) -> List[Axis]:
        """The control axes."""

class DpResult:
    """A DP solve and its forward simulation."""

    status: str
    status_stage: Optional[int]
    total_cost: float
    terminal_cost: float
    final_level: float
    state_names: List[str]
    control_names: List[str]
    evaluations: int
    python_calls: int
    python_seconds: float
    memory_bytes: int
    signal_names: List[str]
    @property
    def signals(self) -> _F64:
        """The recorded signals, shape ``(stages, len(signal_names))``."""
    @property
    def states(self) -> _F64:
        """States, shape ``(stages + 1, n_states)``."""
    @property
    def controls(self) -> _F64:
        """Controls, shape ``(stages, n_controls)``."""
    @property
    def stage_costs(self) -> _F64:
        """Stage costs, shape ``(stages,)``."""
    def to_dict(self) -> Dict[str, Any]:
        """Everything as a plain dict."""

Model = Callable[
    [int, Tuple[_F64, ...], Tuple[_F64, ...], Tuple[float, ...]],
    Union[
        Tuple[Sequence[ArrayLike], ArrayLike, Optional[ArrayLike]],
        # With solve(..., signals=names): the signals, one array per name.
        Tuple[Sequence[ArrayLike], ArrayLike, Optional[ArrayLike], Sequence[ArrayLike]],
    ],
]

def solve(
    model: Model,
    problem: Problem,
    horizon: int,
    x0: ArrayLike,
    *,
    inputs: Optional[Sequence[ArrayLike]] = None,
    forward: str = "value",
    terminal: Optional[Callable[[Tuple[_F64, ...]], ArrayLike]] = None,
    signals: Optional[Sequence[str]] = None,
    state_bounds: Optional[Callable[[int], Tuple[ArrayLike, ArrayLike]]] = None,
    control_bounds: Optional[Callable[[int, Tuple[float, ...]], Tuple[ArrayLike, ArrayLike]]] = None,
) -> DpResult:
    """Solves ``problem`` over ``horizon`` stages for a vectorised model and simulates from ``x0``.
    ``forward``: ``"value"``, ``"policy"`` or ``"interpolated_policy"``; ``terminal``: a
    vectorised terminal cost ``F(x)`` (a tuple of same-shape arrays in, one array out);
    ``signals``: names of the signals the model returns as a fourth output, recorded along the
    forward pass (``DpResult.signals``); ``state_bounds(k) -> (lo, hi)`` and
    ``control_bounds(k, w) -> (lo, hi)``: per-stage bounds of the continuous axes (the grids
    keep their points' count and spacing)."""

def two_tanks_rust(
    states: int = 51,
    controls: int = 21,
    stages: int = 200,
    ts_s: float = 0.01,
    constraint: str = "level_set",
    *,
    infeasibility_penalty: Optional[float] = None,
    forward: str = "value",
    threads: Optional[int] = None,
    preset: Optional[str] = None,
) -> DpResult:
    """The Rust two-tank benchmark model, for comparison with a numpy model."""

def hev_rust(
    method: str = "level_set",
    stages: Optional[int] = None,
    soc_points: int = 61,
    split_points: int = 21,
) -> DpResult:
    """The Rust HEV example (crates/dp/examples/dpm_hev) with a method of python/examples/hev.py
    (the boundary line's included: ``"dpm_preset_boundary_line"``,
    ``"dpm_preset_boundary_line_fixed"``, ``"boundary_line_reachability"``,
    ``"boundary_line_fixed"``)."""

# ----- lifedrive.ems ----------------------------------------------------------------------

class StageTables:
    """The stage tables of one cycle."""

    @property
    def cycle_name(self) -> str:
        """The cycle's name."""
    @property
    def step_s(self) -> float:
        """Step, s."""
    @property
    def distance_m(self) -> float:
        """Distance, m."""
    def __len__(self) -> int: ...

class EmsResult:
    """The outcome of one strategy on one cycle."""

    @property
    def strategy(self) -> str: ...
    @property
    def beta(self) -> float: ...
    @property
    def cycle(self) -> str: ...
    @property
    def distance_km(self) -> float: ...
    @property
    def energy_kwh(self) -> float: ...
    @property
    def energy_kwh_per_100km(self) -> float: ...
    @property
    def battery_energy_j(self) -> float: ...
    @property
    def shift_count(self) -> int: ...
    @property
    def fatigue_deviation_sq(self) -> float: ...
    @property
    def damage_difference(self) -> float: ...
    @property
    def objective_j(self) -> float: ...
    @property
    def damage_ratio(self) -> float: ...
    @property
    def service_life_km(self) -> float: ...
    @property
    def limiting_part(self) -> str: ...
    @property
    def runtime_s(self) -> float: ...
    @property
    def tables_s(self) -> float: ...
    @property
    def evaluations(self) -> int: ...
    @property
    def fallbacks(self) -> int: ...
    def trajectory(self) -> Dict[str, _F64]:
        """The per-step trajectory: one numpy array per step-record field."""
    def to_dict(self) -> Dict[str, Any]:
        """The summary with the keys of ``speed4e dp --json`` (conventions, static limits,
        limiting mode, per-part pitting and bending, overload) plus ``trajectory``."""

class Ems:
    """The Speed4E powertrain with its maps and gear parts."""

    @staticmethod
    def load(
        dir: _Path,
        *,
        miner: str = "elementary",
        static: str = "proportional",
        flanks: str = "worse-flank-life",
        beta_scaling: str = "raw",
        static_limits: str = "enforce",
        allow_implausible: bool = False,
        em1_step_nm: float = 4.0,
        threads: Optional[int] = None,
        on_unfollowable: str = "error",
    ) -> "Ems":
        """Loads a maps directory; the keywords are the CLI's ``--miner``, ``--static``,
        ``--flanks``, ``--beta-scaling``, ``--static-limits``, ``--allow-implausible``,
        ``--threads`` (``None``: all cores; results do not depend on it) and
        ``--on-unfollowable`` (``"error"`` or ``"drive"``: drive a step the car cannot follow
        with the most it delivers and count the shortfall in ``undelivered``)."""
    @property
    def settings(self) -> Dict[str, Any]:
        """``em1_step_nm``, ``conventions``, ``static_limits`` and ``threads`` of the study."""
    @property
    def knobs(self) -> Dict[str, float]:
        """The calibration knobs: ``mass_kg``, ``sun_face_width_mm``, ``pinion_face_width_mm``."""
    def with_knobs(
        self,
        *,
        mass_kg: Optional[float] = None,
        sun_face_width_mm: Optional[float] = None,
        pinion_face_width_mm: Optional[float] = None,
    ) -> "Ems":
        """The same study with some knobs changed (a design of a sweep)."""
    def stage_tables(self, cycle: Cycle) -> StageTables:
        """The stage tables of a cycle."""
    def dp(self, tables: StageTables, beta: float) -> EmsResult:
        """The offline optimum for fatigue weight ``beta``."""
    def time_dp(self, tables: StageTables, beta: float, repeats: int) -> List[float]:
        """Seconds of ``repeats`` Rust ``Ems::dp`` calls timed inside Rust (benchmark reference)."""
    def dp_sweep(self, tables: StageTables, betas: Sequence[float]) -> List[EmsResult]:
        """DP for every beta on one reused workspace."""
    def mpc(
        self,
        tables: StageTables,
        beta: float,
        prediction_horizon: int = 9,
        control_horizon: int = 1,
        predictor: str = "exp-decay",
        speed: str = "hold",
        trips_dir: Optional[_Path] = None,
    ) -> EmsResult:
        """The receding-horizon controller; ``predictor`` as ``speed4e mpc --predictor``
        (``exp-decay``, ``hold``, ``perfect``, ``constant-acceleration``,
        ``decaying-acceleration``, ``markov``, ``arx``; the last two fitted on the train trips of
        ``trips_dir/SPLIT.tsv``)."""
    def sensitivity(self, cycle: Cycle) -> Dict[str, Any]:
        """``speed4e sensitivity --json`` on ``cycle``: ``sets`` (16 convention sets, each
        recalibrated, swept over eq. (20), MPC against DP), ``closest_to_paper``, ``seconds``,
        ``threads``."""

class Command:
    """What the controller commands for one step."""

    @property
    def step(self) -> int:
        """The step decided (0, 1, ... since the start)."""
    @property
    def control(self) -> int:
        """The control's index in the step's table."""
    @property
    def em1_torque_nm(self) -> float:
        """EM1 torque command, N m."""
    @property
    def gear(self) -> int:
        """ST2 position command: 0 neutral, 1 first, 2 second."""
    @property
    def status(self) -> str:
        """``solved``, ``planned``, ``target_missed`` or ``fallback``."""
    @property
    def fallback_reason(self) -> Optional[str]:
        """``horizon`` or ``plant_rejected`` for a fallback, else ``None``."""
    @property
    def horizon(self) -> int:
        """Stages of the horizon solved for this command."""
    @property
    def solve_s(self) -> float:
        """The controller's computing time for this command, s."""
    @property
    def evaluations(self) -> int:
        """``(state, control)`` evaluations of the backward passes run for it."""
    def to_dict(self) -> Dict[str, Any]:
        """Everything as a dict."""

class Speed4eController:
    """The Speed4E MPC strategy as a controller a Python plant loop steps once per step."""

    def __init__(
        self,
        study: Ems,
        beta: float,
        *,
        prediction_horizon: int = 9,
        control_horizon: int = 1,
        predictor: str = "exp-decay",
        speed: str = "hold",
        trips_dir: Optional[_Path] = None,
        step_s: float = 1.0,
        steps: Optional[int] = None,
    ) -> None:
        """Built once with the options of ``Ems.mpc`` and started (``start(steps)``)."""
    def start(self, steps: Optional[int] = None) -> None:
        """A new run at step 0 in neutral; ``steps``: the run's length (the horizon shrinks at
        its end, as ``Ems.mpc``), ``None``: unbounded."""
    def step(
        self,
        speed_m_s: float,
        acceleration_m_s2: float,
        grade: float = 0.0,
        duration_s: Optional[float] = None,
    ) -> Command:
        """Decides the next step from what the plant measured over it."""
    @property
    def gear(self) -> int:
        """The engaged ST2 position."""
    @property
    def next_step(self) -> int:
        """The step the next call decides."""
    @property
    def step_s(self) -> float:
        """Step duration the controller was built for, s."""

def trip_split(dir: _Path) -> List[Tuple[str, str]]:
    """The trips of ``dir/SPLIT.tsv`` as ``(path, "train" | "test")``."""

def paper_beta(p: int) -> float:
    """``beta_p`` of the paper's eq. (20), ``p`` in 0..=19."""

def paper_betas() -> List[float]:
    """The 20 weights of eq. (20)."""
