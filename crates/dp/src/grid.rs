//! Per-stage state grids, point location and multilinear interpolation (internal).
//!
//! Rules (documented in the crate docs):
//! - A query outside `[lo, hi]` of a continuous axis by more than [`TOL`] cell widths is outside the
//!   grid, hence infeasible: nothing is ever extrapolated or clamped silently. Within the tolerance
//!   it is taken as the bound.
//! - A query within [`TOL`] cell widths of a node is taken as that node, so that on-grid queries
//!   (categorical-like continuous problems, states that stay put) never see their neighbours.
//! - Corners of positive weight are combined as `sum w_c V_c`; one infinite corner makes the result
//!   infinite (there are no `-inf` values, so no NaN can arise).
//! - Categorical axes match exactly or not at all.

use crate::Axis;

/// Relative tolerance, in cell widths, for "outside the grid" and "on a node".
pub(crate) const TOL: f64 = 1e-9;

/// Largest number of continuous state axes (an interpolation touches `2^n` corners).
pub(crate) const MAX_CONTINUOUS: usize = 16;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum LocKind {
    Uniform,
    Grid,
    Categorical,
    /// Categorical with values `0, 1, ..., n-1`: O(1) exact lookup.
    CategoricalIota,
}

/// How to locate a value on one state axis at one stage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct AxisLoc {
    pub(crate) kind: LocKind,
    pub(crate) n: usize,
    pub(crate) stride: usize,
    pub(crate) lo: f64,
    pub(crate) hi: f64,
    /// Cells per unit (uniform axes).
    pub(crate) inv_h: f64,
    /// `n - 1` as a float.
    pub(crate) last: f64,
    /// `n - 1 + TOL`: the largest position inside.
    pub(crate) last_tol: f64,
    /// Offset of this axis' points in the stage's coordinate block.
    pub(crate) off: usize,
}

impl Default for AxisLoc {
    fn default() -> Self {
        Self {
            kind: LocKind::Categorical,
            n: 1,
            stride: 1,
            lo: 0.0,
            hi: 0.0,
            inv_h: 0.0,
            last: 0.0,
            last_tol: 0.0,
            off: 0,
        }
    }
}

/// The located cell of a query: a base node index and the active (off-node) continuous axes.
#[derive(Debug, Clone)]
pub(crate) struct Cell {
    /// Queries whose value needed the finite-corner fallback (a diagnostic count).
    pub(crate) renormalised: u64,
    pub(crate) base: usize,
    pub(crate) m: usize,
    pub(crate) stride: [usize; MAX_CONTINUOUS],
    pub(crate) frac: [f64; MAX_CONTINUOUS],
}

impl Default for Cell {
    fn default() -> Self {
        Self {
            renormalised: 0,
            base: 0,
            m: 0,
            stride: [0; MAX_CONTINUOUS],
            frac: [0.0; MAX_CONTINUOUS],
        }
    }
}

/// Outcome of locating a query.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Located {
    Inside,
    /// Outside the grid (or not a category) on this axis.
    Outside(usize),
    /// NaN on this axis.
    Nan(usize),
}

/// Position of `x` on one axis: the left node and the fraction towards the next (0 on a node),
/// or `None` outside the grid (or not a category, or NaN).
#[inline(always)]
fn axis_pos(loc: &AxisLoc, coords: &[f64], x: f64) -> Option<(usize, f64)> {
    match loc.kind {
        LocKind::Uniform => {
            let t = (x - loc.lo) * loc.inv_h;
            if !(t >= -TOL && t <= loc.last_tol) {
                return None;
            }
            // Truncation is floor for t >= 0, and within the tolerance below 0 it gives node 0
            // with a tiny negative fraction that `snap` removes. `t` is in range, so a
            // conversion to `u32` gives the same node as any other; it is the one whose
            // saturation x86-64 does without compares (max, min, convert), and there is no libm
            // call.
            let i = t as u32;
            Some(snap(i as usize, t - f64::from(i), loc.n))
        }
        LocKind::CategoricalIota => {
            let i = x as i64;
            if !(x >= 0.0 && (i as usize) < loc.n && i as f64 == x) {
                return None;
            }
            Some((i as usize, 0.0))
        }
        LocKind::Grid => {
            let pts = &coords[loc.off..loc.off + loc.n];
            let (first, last) = (pts[0], pts[loc.n - 1]);
            let tol_lo = TOL * (pts[1] - first);
            let tol_hi = TOL * (last - pts[loc.n - 2]);
            if !(x >= first - tol_lo && x <= last + tol_hi) {
                return None;
            }
            let xc = x.clamp(first, last);
            // First point above xc, minus one: the cell's left node, kept inside 0..n-1.
            let i = pts
                .partition_point(|&p| p <= xc)
                .saturating_sub(1)
                .min(loc.n - 2);
            let f = (xc - pts[i]) / (pts[i + 1] - pts[i]);
            Some(snap(i, f, loc.n))
        }
        LocKind::Categorical => {
            let pts = &coords[loc.off..loc.off + loc.n];
            pts.binary_search_by(|p| p.total_cmp(&x))
                .ok()
                .map(|i| (i, 0.0))
        }
    }
}

/// Locates `x` on the stage described by `locs` (one per state axis) and `coords`.
#[inline(always)]
pub(crate) fn locate(locs: &[AxisLoc], coords: &[f64], x: &[f64], cell: &mut Cell) -> Located {
    cell.base = 0;
    cell.m = 0;
    for (j, (loc, &xj)) in locs.iter().zip(x).enumerate() {
        let Some((i, f)) = axis_pos(loc, coords, xj) else {
            return outside_or_nan(j, xj);
        };
        cell.base += i * loc.stride;
        if f > 0.0 {
            cell.stride[cell.m] = loc.stride;
            cell.frac[cell.m] = f;
            cell.m += 1;
        }
    }
    Located::Inside
}

/// A located cell with at most two off-node axes, kept in registers: two slots of a stride and a
/// fraction, a slot with fraction 0 being unused. [`locate_small`] fills slot 0 first;
/// [`UniformAxes`] gives slot `j` to axis `j` (no counting). Either way the interpolation is the
/// same arithmetic on the same corners as [`interp`] over the off-node axes in axis order.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SmallCell {
    base: usize,
    s0: usize,
    f0: f64,
    s1: usize,
    f1: f64,
}

/// As [`locate`], for stages with at most two continuous axes (the common case, and the fast
/// one: no memory round trip).
#[inline(always)]
pub(crate) fn locate_small(
    locs: &[AxisLoc],
    coords: &[f64],
    x: &[f64],
) -> Result<SmallCell, Located> {
    let mut c = SmallCell {
        base: 0,
        s0: 0,
        f0: 0.0,
        s1: 0,
        f1: 0.0,
    };
    for (j, (loc, &xj)) in locs.iter().zip(x).enumerate() {
        let Some((i, f)) = axis_pos(loc, coords, xj) else {
            return Err(outside_or_nan(j, xj));
        };
        c.base += i * loc.stride;
        if f > 0.0 {
            if c.f0 == 0.0 {
                c.s0 = loc.stride;
                c.f0 = f;
            } else {
                c.s1 = loc.stride;
                c.f1 = f;
            }
        }
    }
    Ok(c)
}

/// How the next stage's states are located for [`SmallCell`] interpolation: the general way
/// ([`AnySmall`]) or, when every state axis is uniform, with the axes' parameters held in
/// fixed-size arrays ([`UniformAxes`]), which saves the per-axis kind dispatch and loop.
pub(crate) trait SmallLocator: Sync {
    /// The number of state axes this locator is made for (0: any).
    const AXES: usize = 0;

    /// As [`locate_small`].
    fn locate(&self, locs: &[AxisLoc], coords: &[f64], x: &[f64]) -> Result<SmallCell, Located>;

    /// [`SmallLocator::locate`]'s cell if `x` is inside, `None` otherwise (outside or NaN, not
    /// saying which).
    #[inline(always)]
    fn locate_inside(&self, locs: &[AxisLoc], coords: &[f64], x: &[f64]) -> Option<SmallCell> {
        self.locate(locs, coords, x).ok()
    }

    /// [`interp_small_pair`] at `x` if `x` is inside, `None` otherwise: the block evaluation's
    /// fast path.
    #[inline(always)]
    fn interp_pair_inside(
        &self,
        locs: &[AxisLoc],
        coords: &[f64],
        pairs: &[[f64; 2]],
        x: &[f64],
    ) -> Option<[f64; 2]> {
        self.locate_inside(locs, coords, x)
            .map(|c| interp_small_pair(pairs, &c))
    }

    /// The two uniform axes of this locator, for the AVX2 block kernel (`None`: not two
    /// uniform axes).
    #[inline(always)]
    fn uniform2(&self) -> Option<crate::simd::Uniform2> {
        None
    }
}

/// [`locate_small`] itself, for any mix of axis kinds.
#[derive(Debug, Clone, Copy)]
pub(crate) struct AnySmall;

impl SmallLocator for AnySmall {
    #[inline(always)]
    fn locate(&self, locs: &[AxisLoc], coords: &[f64], x: &[f64]) -> Result<SmallCell, Located> {
        locate_small(locs, coords, x)
    }
}

/// `D` categorical state axes of values `0, 1, ..., n-1` (and no other), located as
/// [`axis_pos`] does, bit for bit: every query is a node or outside, so the cell is the node
/// itself and the interpolation reads the next value table at it (a node's weight is exactly 1).
#[derive(Debug, Clone, Copy)]
pub(crate) struct IotaAxes<const D: usize> {
    n: [usize; D],
    stride: [usize; D],
}

impl<const D: usize> IotaAxes<D> {
    /// The axes of `locs` if there are exactly `D`, all [`LocKind::CategoricalIota`].
    pub(crate) fn of(locs: &[AxisLoc]) -> Option<Self> {
        if locs.len() != D || locs.iter().any(|l| l.kind != LocKind::CategoricalIota) {
            return None;
        }
        Some(Self {
            n: std::array::from_fn(|j| locs[j].n),
            stride: std::array::from_fn(|j| locs[j].stride),
        })
    }
}

impl<const D: usize> SmallLocator for IotaAxes<D> {
    const AXES: usize = D;

    #[inline(always)]
    fn locate(&self, _locs: &[AxisLoc], _coords: &[f64], x: &[f64]) -> Result<SmallCell, Located> {
        let Some(x) = x.get(..D) else {
            return Err(Located::Outside(0));
        };
        let mut base = 0;
        for (j, &xj) in x.iter().enumerate() {
            // As in `axis_pos`.
            let i = xj as i64;
            if !(xj >= 0.0 && (i as usize) < self.n[j] && i as f64 == xj) {
                return Err(outside_or_nan(j, xj));
            }
            base += i as usize * self.stride[j];
        }
        Ok(SmallCell {
            base,
            s0: 0,
            f0: 0.0,
            s1: 0,
            f1: 0.0,
        })
    }
}

/// `D` uniform state axes (and no other), located as [`axis_pos`] does, bit for bit.
#[derive(Debug, Clone, Copy)]
pub(crate) struct UniformAxes<const D: usize> {
    lo: [f64; D],
    inv_h: [f64; D],
    last_tol: [f64; D],
    n: [usize; D],
    stride: [usize; D],
}

impl<const D: usize> UniformAxes<D> {
    /// The axes of `locs` if there are exactly `D`, all uniform, the first of stride 1 (as
    /// every stage's first axis is).
    pub(crate) fn of(locs: &[AxisLoc]) -> Option<Self> {
        if locs.len() != D
            || locs.iter().any(|l| l.kind != LocKind::Uniform)
            || locs.first().is_some_and(|l| l.stride != 1)
        {
            return None;
        }
        Some(Self {
            lo: std::array::from_fn(|j| locs[j].lo),
            inv_h: std::array::from_fn(|j| locs[j].inv_h),
            last_tol: std::array::from_fn(|j| locs[j].last_tol),
            n: std::array::from_fn(|j| locs[j].n),
            stride: std::array::from_fn(|j| locs[j].stride),
        })
    }
}

impl<const D: usize> SmallLocator for UniformAxes<D> {
    const AXES: usize = D;

    #[inline(always)]
    fn uniform2(&self) -> Option<crate::simd::Uniform2> {
        Some(crate::simd::Uniform2 {
            lo: self.lo.as_slice().try_into().ok()?,
            inv_h: self.inv_h.as_slice().try_into().ok()?,
            last_tol: self.last_tol.as_slice().try_into().ok()?,
            s1: *self.stride.get(1)?,
        })
        .filter(|_| D == 2)
    }

    #[inline(always)]
    fn locate(&self, _locs: &[AxisLoc], _coords: &[f64], x: &[f64]) -> Result<SmallCell, Located> {
        let Some(x) = x.get(..D) else {
            return Err(Located::Outside(0));
        };
        // Slot j is axis j's (D <= 2 where this is used): no count of off-node axes to keep.
        let mut base = 0;
        let mut s = [0; 2];
        let mut f = [0.0; 2];
        for (j, &xj) in x.iter().enumerate() {
            let t = (xj - self.lo[j]) * self.inv_h[j];
            if !(t >= -TOL && t <= self.last_tol[j]) {
                return Err(outside_or_nan(j, xj));
            }
            // As in `axis_pos`.
            let i = t as u32;
            let (i, fj) = snap(i as usize, t - f64::from(i), self.n[j]);
            base += i * self.stride[j];
            if let (Some(sj), Some(fs)) = (s.get_mut(j), f.get_mut(j)) {
                *sj = self.stride[j];
                *fs = fj;
            }
        }
        Ok(SmallCell {
            base,
            s0: s[0],
            f0: f[0],
            s1: s[1],
            f1: f[1],
        })
    }

    /// Where every axis is strictly inside a cell (the common case), computed axis-parallel
    /// (lane-wise code that LLVM keeps in one SSE2 register for two axes) with one branch for
    /// all axes inside the grid and one for all strictly inside their cells, the node found by
    /// rounding (no conversion, hence no saturation tests), the corners read as two pairs of
    /// neighbours `[b, b + 1]` and `[b + s1, b + s1 + 1]` (axis 0 has stride 1) from one
    /// checked window, and interpolated with no test of the fractions. Elsewhere (a fraction within
    /// [`TOL`] of a node: the snap) it is [`UniformAxes::locate`]'s path. Either way the same
    /// arithmetic as [`interp_small_pair`] after [`UniformAxes::locate`], bit for bit.
    #[inline(always)]
    fn interp_pair_inside(
        &self,
        locs: &[AxisLoc],
        coords: &[f64],
        pairs: &[[f64; 2]],
        x: &[f64],
    ) -> Option<[f64; 2]> {
        /// `1.5 · 2^52`: `t + ROUND` is `ROUND + round(t)` exactly for `|t| < 2^51`.
        const ROUND: f64 = 6_755_399_441_055_744.0;
        let xs: &[f64; D] = x.get(..D)?.try_into().ok()?;
        let t: [f64; D] = std::array::from_fn(|j| (xs[j] - self.lo[j]) * self.inv_h[j]);
        // floor(t), exactly: the nearest integer, less one where it lies above (for any `t`,
        // so that one test below covers both conditions; garbage where `t` is outside, and
        // then unused).
        let y: [f64; D] = std::array::from_fn(|j| t[j] + ROUND);
        let r: [f64; D] = std::array::from_fn(|j| y[j] - ROUND);
        let down: [bool; D] = std::array::from_fn(|j| r[j] > t[j]);
        // `r - 0` is `r`: the subtraction of a mask-selected one is the branch-free floor.
        let f: [f64; D] = std::array::from_fn(|j| t[j] - (r[j] - if down[j] { 1.0 } else { 0.0 }));
        // Every axis inside the grid and strictly inside its cell; `&`, not `&&`: no early
        // exit. Outside, NaN or on a node, `locate` decides.
        let mut mid = true;
        for ((&tj, &hi), fj) in t.iter().zip(&self.last_tol).zip(f) {
            mid &= (tj >= -TOL) & (tj <= hi) & ((fj - 0.5).abs() < 0.5 - TOL);
        }
        if !mid {
            return self
                .locate(locs, coords, x)
                .ok()
                .map(|c| interp_small_pair(pairs, &c));
        }
        // Strictly inside a cell: t > TOL, so floor(t) is the truncation `locate` takes, and
        // `f` the same fraction.
        let i: [usize; D] = std::array::from_fn(|j| {
            (y[j].to_bits().wrapping_sub(ROUND.to_bits()) as usize)
                .wrapping_sub(usize::from(down[j]))
        });
        let lerp = lerp_pair;
        match (i.as_slice(), f.as_slice(), self.stride.as_slice()) {
            (&[i0], &[f0], _) => {
                let [a, z] = pairs.get(i0..)?.first_chunk::<2>()?;
                Some(lerp(f0, *a, *z))
            }
            (&[i0, i1], &[f0, f1], &[_, s1]) => {
                // One window of `s1 + 2` nodes holds the four corners: its first two and its
                // last two.
                let w = pairs.get(i0 + i1 * s1..)?.get(..s1 + 2)?;
                let ([a0, z0], [a1, z1]) = (w.first_chunk::<2>()?, w.last_chunk::<2>()?);
                Some(lerp(f1, lerp(f0, *a0, *z0), lerp(f0, *a1, *z1)))
            }
            _ => self
                .locate(locs, coords, x)
                .ok()
                .map(|c| interp_small_pair(pairs, &c)),
        }
    }
}

/// Multilinear interpolation over a [`SmallCell`].
#[inline(always)]
pub(crate) fn interp_small(v: &[f64], c: &SmallCell) -> f64 {
    interp_slots(v, c, |f, a, z| (1.0 - f) * a + f * z)
}

/// [`interp_small`] of two interleaved tables at once, lane by lane the same arithmetic.
#[inline(always)]
pub(crate) fn interp_small_pair(v: &[[f64; 2]], c: &SmallCell) -> [f64; 2] {
    interp_slots(v, c, lerp_pair)
}

/// `(1 - f) a + f z`, lane by lane.
#[inline(always)]
fn lerp_pair(f: f64, a: [f64; 2], z: [f64; 2]) -> [f64; 2] {
    let g = 1.0 - f;
    [g * a[0] + f * z[0], g * a[1] + f * z[1]]
}

/// The corners of `c` in `v` combined by `lerp`, over the off-node slots in order.
#[inline(always)]
fn interp_slots<T: Copy>(v: &[T], c: &SmallCell, lerp: impl Fn(f64, T, T) -> T) -> T {
    let b = c.base;
    if c.f1 > 0.0 {
        let (lo, hi) = if c.f0 > 0.0 {
            (
                lerp(c.f0, v[b], v[b + c.s0]),
                lerp(c.f0, v[b + c.s1], v[b + c.s0 + c.s1]),
            )
        } else {
            (v[b], v[b + c.s1])
        };
        lerp(c.f1, lo, hi)
    } else if c.f0 > 0.0 {
        lerp(c.f0, v[b], v[b + c.s0])
    } else {
        v[b]
    }
}

#[inline]
fn outside_or_nan(j: usize, x: f64) -> Located {
    if x.is_nan() {
        Located::Nan(j)
    } else {
        Located::Outside(j)
    }
}

/// Snaps a fraction within [`TOL`] of either node onto it.
#[inline]
fn snap(i: usize, f: f64, n: usize) -> (usize, f64) {
    // One comparison on the common path: f strictly inside (TOL, 1 - TOL).
    if (f - 0.5).abs() < 0.5 - TOL {
        (i, f)
    } else if f < TOL {
        (i.min(n - 1), 0.0)
    } else if f > 1.0 - TOL {
        ((i + 1).min(n - 1), 0.0)
    } else {
        (i, f)
    }
}

/// Multilinear interpolation of `v` over the located cell.
#[inline(always)]
pub(crate) fn interp(v: &[f64], cell: &Cell) -> f64 {
    let b = cell.base;
    match cell.m {
        0 => v[b],
        1 => {
            let (s, f) = (cell.stride[0], cell.frac[0]);
            (1.0 - f) * v[b] + f * v[b + s]
        }
        2 => {
            let (s0, f0, s1, f1) = (cell.stride[0], cell.frac[0], cell.stride[1], cell.frac[1]);
            let g0 = 1.0 - f0;
            let lo = g0 * v[b] + f0 * v[b + s0];
            let hi = g0 * v[b + s1] + f0 * v[b + s0 + s1];
            (1.0 - f1) * lo + f1 * hi
        }
        m => {
            let mut acc = 0.0;
            for mask in 0..(1usize << m) {
                let mut w = 1.0;
                let mut idx = b;
                for d in 0..m {
                    if mask >> d & 1 == 1 {
                        w *= cell.frac[d];
                        idx += cell.stride[d];
                    } else {
                        w *= 1.0 - cell.frac[d];
                    }
                }
                acc += w * v[idx];
            }
            acc
        }
    }
}

/// Multilinear interpolation over the finite corners only, with their weights renormalised to one;
/// infinite if no corner of positive weight is finite. The rare path of
/// [`InfiniteCorners::Renormalise`](crate::InfiniteCorners::Renormalise).
pub(crate) fn interp_finite(v: &[f64], base: usize, strides: &[usize], fracs: &[f64]) -> f64 {
    let m = strides.len();
    let mut acc = 0.0;
    let mut wsum = 0.0;
    for mask in 0..(1usize << m) {
        let mut w = 1.0;
        let mut idx = base;
        for d in 0..m {
            if mask >> d & 1 == 1 {
                w *= fracs[d];
                idx += strides[d];
            } else {
                w *= 1.0 - fracs[d];
            }
        }
        let vi = v[idx];
        if vi < f64::INFINITY {
            acc += w * vi;
            wsum += w;
        }
    }
    if wsum > 0.0 {
        acc / wsum
    } else {
        f64::INFINITY
    }
}

impl Cell {
    /// [`interp_finite`] over this cell.
    pub(crate) fn interp_finite(&self, v: &[f64]) -> f64 {
        interp_finite(v, self.base, &self.stride[..self.m], &self.frac[..self.m])
    }
}

impl SmallCell {
    /// [`interp_finite`] over this cell (its used slots, in order).
    pub(crate) fn interp_finite(&self, v: &[f64]) -> f64 {
        let mut strides = [0; 2];
        let mut fracs = [0.0; 2];
        let mut m = 0;
        for (s, f) in [(self.s0, self.f0), (self.s1, self.f1)] {
            if f > 0.0 {
                strides[m] = s;
                fracs[m] = f;
                m += 1;
            }
        }
        interp_finite(v, self.base, &strides[..m], &fracs[..m])
    }
}

/// Builds the locators of one stage: `lo`/`hi` are the stage bounds per axis, `coords` receives
/// the stage's points (all axes back to back) and `locs` one locator per axis.
pub(crate) fn build_stage(
    axes: &[Axis],
    strides: &[usize],
    lo: &[f64],
    hi: &[f64],
    coords: &mut [f64],
    locs: &mut [AxisLoc],
) {
    let mut off = 0;
    for (j, a) in axes.iter().enumerate() {
        let n = a.len();
        let pts = &mut coords[off..off + n];
        a.write_points(lo[j], hi[j], pts);
        let kind = if a.is_categorical() {
            if pts.iter().enumerate().all(|(i, &p)| p == i as f64) {
                LocKind::CategoricalIota
            } else {
                LocKind::Categorical
            }
        } else if a.is_uniform() {
            LocKind::Uniform
        } else {
            LocKind::Grid
        };
        let (l, h) = (pts[0], pts[n - 1]);
        let inv_h = if n >= 2 && h > l {
            (n - 1) as f64 / (h - l)
        } else {
            0.0
        };
        locs[j] = AxisLoc {
            kind,
            n,
            stride: strides[j],
            lo: l,
            hi: h,
            inv_h,
            last: (n - 1) as f64,
            last_tol: (n - 1) as f64 + TOL,
            off,
        };
        off += n;
    }
}

/// Writes the coordinates of state node `node` at a stage into `x`.
#[inline]
pub(crate) fn node_state(locs: &[AxisLoc], coords: &[f64], node: usize, x: &mut [f64]) {
    for (loc, xj) in locs.iter().zip(x.iter_mut()) {
        let i = (node / loc.stride) % loc.n;
        *xj = coords[loc.off + i];
    }
}

/// The node nearest to `x` (per axis), or `None` if `x` is outside the grid.
pub(crate) fn nearest_node(locs: &[AxisLoc], coords: &[f64], x: &[f64]) -> Option<usize> {
    let mut cell = Cell::default();
    let mut node = 0;
    for (loc, &xj) in locs.iter().zip(x) {
        let l = AxisLoc { stride: 1, ..*loc };
        if locate(std::slice::from_ref(&l), coords, &[xj], &mut cell) != Located::Inside {
            return None;
        }
        let mut i = cell.base;
        if cell.m == 1 && cell.frac[0] >= 0.5 {
            i += 1;
        }
        node += i * loc.stride;
    }
    Some(node)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stage(axes: &[Axis]) -> (Vec<f64>, Vec<AxisLoc>) {
        let mut strides = vec![1; axes.len()];
        for j in 1..axes.len() {
            strides[j] = strides[j - 1] * axes[j - 1].len();
        }
        let lo: Vec<f64> = axes.iter().map(Axis::lo).collect();
        let hi: Vec<f64> = axes.iter().map(Axis::hi).collect();
        let mut coords = vec![0.0; axes.iter().map(Axis::len).sum()];
        let mut locs = vec![AxisLoc::default(); axes.len()];
        build_stage(axes, &strides, &lo, &hi, &mut coords, &mut locs);
        (coords, locs)
    }

    #[test]
    fn bilinear_is_exact_for_bilinear_functions() {
        let axes = [
            Axis::uniform("a", 0.0, 1.0, 3).unwrap(),
            Axis::grid("b", vec![-1.0, 0.0, 2.0, 5.0]).unwrap(),
        ];
        let (coords, locs) = stage(&axes);
        let f = |x: &[f64]| 1.0 + 2.0 * x[0] - x[1] + 0.5 * x[0] * x[1];
        let mut v = vec![0.0; 12];
        let mut x = [0.0; 2];
        for (node, vn) in v.iter_mut().enumerate() {
            node_state(&locs, &coords, node, &mut x);
            *vn = f(&x);
        }
        let mut cell = Cell::default();
        for q in [[0.3, 1.7], [0.0, -1.0], [1.0, 5.0], [0.75, 3.3]] {
            assert_eq!(locate(&locs, &coords, &q, &mut cell), Located::Inside);
            assert!((interp(&v, &cell) - f(&q)).abs() < 1e-12);
        }
        assert_eq!(
            locate(&locs, &coords, &[1.1, 0.0], &mut cell),
            Located::Outside(0)
        );
        assert_eq!(
            locate(&locs, &coords, &[0.5, f64::NAN], &mut cell),
            Located::Nan(1)
        );
    }

    #[test]
    fn infinite_corner_poisons_only_positive_weights() {
        let axes = [Axis::uniform("a", 0.0, 2.0, 3).unwrap()];
        let (coords, locs) = stage(&axes);
        let v = [1.0, 2.0, f64::INFINITY];
        let mut cell = Cell::default();
        locate(&locs, &coords, &[1.0], &mut cell);
        assert_eq!(interp(&v, &cell), 2.0);
        locate(&locs, &coords, &[1.0 + 1e-12], &mut cell);
        assert_eq!(interp(&v, &cell), 2.0);
        locate(&locs, &coords, &[1.5], &mut cell);
        assert_eq!(interp(&v, &cell), f64::INFINITY);
        locate(&locs, &coords, &[0.5], &mut cell);
        assert_eq!(interp(&v, &cell), 1.5);
    }

    #[test]
    fn categorical_matches_exactly() {
        let axes = [
            Axis::categorical("g", vec![0.0, 1.0, 2.0]).unwrap(),
            Axis::categorical("h", vec![-1.0, 3.0]).unwrap(),
        ];
        let (coords, locs) = stage(&axes);
        assert_eq!(locs[0].kind, LocKind::CategoricalIota);
        assert_eq!(locs[1].kind, LocKind::Categorical);
        let mut cell = Cell::default();
        assert_eq!(
            locate(&locs, &coords, &[2.0, 3.0], &mut cell),
            Located::Inside
        );
        assert_eq!((cell.base, cell.m), (5, 0));
        assert_eq!(
            locate(&locs, &coords, &[1.5, 3.0], &mut cell),
            Located::Outside(0)
        );
        assert_eq!(
            locate(&locs, &coords, &[1.0, 0.0], &mut cell),
            Located::Outside(1)
        );
        assert_eq!(nearest_node(&locs, &coords, &[1.0, -1.0]), Some(1));
    }

    #[test]
    fn general_interpolation_in_three_dimensions() {
        let axes = [
            Axis::uniform("a", 0.0, 1.0, 2).unwrap(),
            Axis::uniform("b", 0.0, 1.0, 3).unwrap(),
            Axis::grid("c", vec![0.0, 0.5, 2.0]).unwrap(),
        ];
        let (coords, locs) = stage(&axes);
        let f = |x: &[f64]| x[0] + 2.0 * x[1] - 3.0 * x[2] + x[0] * x[1] * x[2];
        let mut v = vec![0.0; 18];
        let mut x = [0.0; 3];
        for (node, vn) in v.iter_mut().enumerate() {
            node_state(&locs, &coords, node, &mut x);
            *vn = f(&x);
        }
        let mut cell = Cell::default();
        let q = [0.3, 0.2, 1.1];
        assert_eq!(locate(&locs, &coords, &q, &mut cell), Located::Inside);
        assert_eq!(cell.m, 3);
        assert!((interp(&v, &cell) - f(&q)).abs() < 1e-12);
        assert_eq!(nearest_node(&locs, &coords, &q), Some(6));
    }

    /// Queries on nodes, within the tolerance of nodes and bounds, inside cells and outside.
    fn queries(n: usize) -> Vec<f64> {
        let mut q = vec![-0.5, -1e-12, 1.0 + 1e-12, 1.5, f64::NAN, f64::INFINITY];
        for i in 0..n {
            let x = i as f64 / (n - 1) as f64;
            q.extend([x, x + 1e-13, x - 1e-13, x + 0.37 / (n - 1) as f64]);
        }
        q
    }

    #[test]
    fn uniform_locator_equals_the_general_one_bit_for_bit() {
        let axes = [
            Axis::uniform("a", 0.0, 1.0, 5).unwrap(),
            Axis::uniform("b", 0.0, 1.0, 4).unwrap(),
        ];
        let (coords, locs) = stage(&axes);
        let v: Vec<f64> = (0..20).map(|i| (i as f64 * 0.731).sin()).collect();
        let l: Vec<f64> = (0..20).map(|i| (i as f64 * 0.377).cos() - 0.5).collect();
        let pairs: Vec<[f64; 2]> = v.iter().zip(&l).map(|(&a, &b)| [a, b]).collect();
        let two = UniformAxes::<2>::of(&locs).unwrap();
        let (qa, qb) = (queries(5), queries(4));
        let mut inside = 0;
        for &a in &qa {
            for &b in &qb {
                let x = [a, b];
                let want = locate_small(&locs, &coords, &x);
                let got = two.locate(&locs, &coords, &x);
                match (want, got) {
                    (Ok(w), Ok(g)) => {
                        inside += 1;
                        assert_eq!(
                            interp_small(&v, &w).to_bits(),
                            interp_small(&v, &g).to_bits()
                        );
                        let [pv, pl] = interp_small_pair(&pairs, &g);
                        assert_eq!(pv.to_bits(), interp_small(&v, &w).to_bits());
                        assert_eq!(pl.to_bits(), interp_small(&l, &w).to_bits());
                    }
                    (Err(w), Err(g)) => assert_eq!(w, g, "at {x:?}"),
                    (w, g) => panic!("at {x:?}: general {w:?}, uniform {g:?}"),
                }
            }
        }
        assert!(inside > 100);
        let one = UniformAxes::<1>::of(&locs[..1]).unwrap();
        for &a in &qa {
            let (w, g) = (
                locate_small(&locs[..1], &coords, &[a]),
                one.locate(&[], &[], &[a]),
            );
            assert_eq!(
                w.map(|c| interp_small(&v, &c).to_bits()),
                g.map(|c| interp_small(&v, &c).to_bits())
            );
        }
        assert!(UniformAxes::<1>::of(&locs).is_none());
    }

    #[test]
    fn iota_locator_equals_the_general_one() {
        let axes = [Axis::categorical("g", vec![0.0, 1.0, 2.0]).unwrap()];
        let (coords, locs) = stage(&axes);
        let v = [0.25, -3.0, f64::INFINITY];
        let one = IotaAxes::<1>::of(&locs).unwrap();
        let mut inside = 0;
        for x in [
            -1.0,
            -0.0,
            0.0,
            0.5,
            1.0,
            1.0 + 1e-15,
            2.0,
            3.0,
            1e300,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ] {
            let (w, g) = (
                locate_small(&locs, &coords, &[x]),
                one.locate(&[], &[], &[x]),
            );
            match (w, g) {
                (Ok(w), Ok(g)) => {
                    inside += 1;
                    assert_eq!(
                        interp_small(&v, &w).to_bits(),
                        interp_small(&v, &g).to_bits()
                    );
                }
                (Err(w), Err(g)) => assert_eq!(w, g, "at {x}"),
                (w, g) => panic!("at {x}: general {w:?}, iota {g:?}"),
            }
        }
        assert_eq!(inside, 4);
        assert!(UniformAxes::<1>::of(&locs).is_none());
        let uniform = [Axis::uniform("a", 0.0, 1.0, 3).unwrap()];
        assert!(IotaAxes::<1>::of(&stage(&uniform).1).is_none());
    }
}
