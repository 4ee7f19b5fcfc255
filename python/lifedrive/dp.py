"""The generic dynamic-programming engine for vectorised numpy models (DPM's way).

A model is a Python function called once per stage on numpy arrays of the whole state x control
grid::

    def model(k, x, u, w):
        # k: stage index (0 .. horizon-1)
        # x: tuple of arrays, one per state axis, shape (n_nodes, 1)
        # u: tuple of arrays, one per control axis, shape (1, n_controls)
        # w: tuple of floats, this stage's exogenous inputs (``inputs[i][k]``)
        x_next = (x[0] + u[0],)            # one array per state, broadcast to (n_nodes, n_controls)
        cost = u[0] ** 2 + x[0] ** 2       # stage cost
        infeasible = None                  # or a boolean array; +inf costs are infeasible too
        return x_next, cost, infeasible

Every output broadcasts to ``(n_nodes, n_controls)`` (a DPM model's ``X{i}``, ``C{1}``, ``I``);
nodes and controls run with the first axis fastest. The Rust engine calls the function once per
stage of the backward pass and caches its arrays, so its inner loop never calls Python; the
forward pass calls it once per stage with one row (``n_nodes = 1``) at the actual state. A fresh
output array (one only the returned tuple references) is read in place, not copied; an array
the model also keeps elsewhere is copied, so a model may reuse its own buffers safely. On more
than one thread (``Problem(threads=...)`` not 1) the call for stage ``k - 1`` runs on a thread of
its own while the engine works on stage ``k``, so the Python time overlaps the engine's; numpy
releases the GIL in its loops, so the model may then run for two stages at once: it must be a
function of its arguments (as DPM's are), keeping no state between calls.

A terminal cost ``F(x_N)`` is ``solve(..., terminal=F)``: ``F(x)`` gets a tuple of arrays of one
shape (one per state) and returns the costs in that shape; it is called once on every state the
backward pass needs (the grid nodes and the last stage's next states) and once per other state
(the final state of the forward pass). ``+inf`` marks a forbidden final state.

Signals (DPM's ``out``): with ``solve(..., signals=["i_batt", ...])`` the model may return a
fourth output, a sequence of arrays (one per name, broadcast like the cost); the forward pass
records them at its chosen controls (``DpResult.signals``, shape ``(stages, n_signals)``), from
the same call that gave the step, so nothing is computed twice. The backward pass ignores them.

The options of the Rust crate: continuous (uniform or grid) and categorical axes, true infinite
or DPM's finite infeasibility, renormalised interpolation, full or policy-only storage, hard,
penalty, level-set and boundary-line (``FinalConstraint.boundary_line``) final constraints, the
target tolerance and the memory limit (``Problem(..., target_tolerance=, max_memory_bytes=)``),
value- and policy-based forward passes, and DPM's
preset (``Problem(..., preset="dpm", infeasibility_penalty=MyInf)``, ``terminal``,
``level_set_variant``), and DPM's interpolated-policy forward pass (``"interpolated_policy"``):
it applies controls off the control grid, so the forward pass calls the model at the actual
state with that one control (``u[j]`` of shape ``(1, 1)``); whether it is feasible is known only
then, so an interpolated control the model rules out at the initial state is reported as
``no_feasible_control`` at stage 0 (a Rust model that rules it out in ``prepare`` gives
``initial_state_infeasible``).

Per-stage bounds (DPM's time-varying grids, the Rust ``Model::state_bounds`` and
``control_bounds``): ``solve(..., state_bounds=f, control_bounds=g)`` with ``f(k) -> (lo, hi)``
(one value per state axis, for stages ``0..=horizon``) and ``g(k, w) -> (lo, hi)`` (per control
axis, stages ``0..horizon-1``, ``w`` the stage's inputs); entries of categorical axes are
ignored. Each axis keeps its number of points and relative spacing, and the model is called on
the stage's own grid. With control bounds the next stage is not called ahead (they are asked
for just before their stage). The boundary line's moving grid works but calls the model once
per node and stage (its nodes are off the axis grid), so it is several times slower than the
fixed grid.
"""

from ._lifedrive import Axis, DpResult, FinalConstraint, Problem, hev_rust, solve, two_tanks_rust

__all__ = [
    "Axis",
    "DpResult",
    "FinalConstraint",
    "Problem",
    "solve",
    "two_tanks_rust",
    "hev_rust",
    "hard",
    "penalty",
    "level_set",
    "boundary_line",
]


def hard(lo, hi):
    """A hard final-state target ``[lo, hi]`` (see :meth:`FinalConstraint.hard`)."""
    return FinalConstraint.hard(lo, hi)


def penalty(lo, hi, weights):
    """A linear penalty outside ``[lo, hi]`` (see :meth:`FinalConstraint.penalty`)."""
    return FinalConstraint.penalty(lo, hi, weights)


def level_set(lo, hi):
    """The level-set final constraint on ``[lo, hi]`` (see :meth:`FinalConstraint.level_set`)."""
    return FinalConstraint.level_set(lo, hi)


def boundary_line(lo, hi, **options):
    """The boundary-line final constraint on ``[lo, hi]`` (see
    :meth:`FinalConstraint.boundary_line` for the options)."""
    return FinalConstraint.boundary_line(lo, hi, **options)
