//! Gridded data: a 1-D curve and a 2-D map on rectilinear axes, with linear and
//! bilinear interpolation and an explicit out-of-grid policy.
//!
//! Both types are validated when they are built, in code or from RON: every
//! value finite, at least two points per axis, strictly increasing axes and
//! value vectors that match the axes. Evaluation therefore has a single error
//! path, the out-of-grid case under [`OutOfGrid::Error`]. The `*_clamped`
//! methods and [`CurveView`] have none at all and are meant for hot loops.

use serde::{Deserialize, Serialize};

use crate::Error;

/// What an interpolator does with a coordinate outside its axis range.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum OutOfGrid {
    /// Return [`Error::OutOfGrid`] naming the axis, the value and the range (the default).
    #[default]
    Error,
    /// Clamp the coordinate to the axis range, i.e. extend the edge values as constants.
    Clamp,
}

/// A piecewise-linear curve `y(x)` through the points `(x[i], y[i])`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Curve1dRaw")]
pub struct Curve1d {
    x: Vec<f64>,
    y: Vec<f64>,
    out_of_grid: OutOfGrid,
}

/// The unvalidated file form of [`Curve1d`].
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Curve1dRaw {
    x: Vec<f64>,
    y: Vec<f64>,
    #[serde(default)]
    out_of_grid: OutOfGrid,
}

impl TryFrom<Curve1dRaw> for Curve1d {
    type Error = Error;
    fn try_from(raw: Curve1dRaw) -> Result<Self, Error> {
        Self::new(raw.x, raw.y, raw.out_of_grid)
    }
}

impl Curve1dRaw {
    /// Validates, naming `field` in any error.
    pub(crate) fn validate_as(self, field: &str) -> Result<Curve1d, Error> {
        Curve1d::try_from(self).map_err(|e| e.within(field))
    }
}

/// Checks that an axis has at least two finite, strictly increasing points.
fn check_axis(field: &str, axis: &[f64]) -> Result<(), Error> {
    if axis.len() < 2 {
        return Err(Error::GridTooShort {
            field: field.to_owned(),
            len: axis.len(),
        });
    }
    check_finite(field, axis)?;
    for (index, pair) in axis.windows(2).enumerate() {
        if pair[1] <= pair[0] {
            return Err(Error::GridNotIncreasing {
                field: field.to_owned(),
                index: index + 1,
                previous: pair[0],
                value: pair[1],
            });
        }
    }
    Ok(())
}

fn check_finite(field: &str, values: &[f64]) -> Result<(), Error> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(Error::GridNotFinite {
            field: field.to_owned(),
            index,
            value: values[index],
        }),
        None => Ok(()),
    }
}

/// Index `j` of the segment `[axis[j], axis[j + 1]]` used for `v`; values
/// outside the axis use the first or last segment. `axis.len() >= 2` is an
/// invariant of every validated grid, so `len - 2` cannot underflow.
#[inline]
pub(crate) fn segment(axis: &[f64], v: f64) -> usize {
    let nodes_at_or_below = axis.partition_point(|&a| a <= v);
    nodes_at_or_below
        .saturating_sub(1)
        .min(axis.len().saturating_sub(2))
}

/// Linear interpolation weight of `v` in `[a0, a1]`; with `(1 - t) y0 + t y1`
/// the result is exact at both nodes.
#[inline]
fn weight(a0: f64, a1: f64, v: f64) -> f64 {
    (v - a0) / (a1 - a0)
}

/// `(1 - t) y0 + t y1`, exact at `t = 0` and `t = 1`, and clamped to the
/// neighbours so that rounding never leaves `[min, max]` of the two (a limit
/// curve that is flat at -43 N m interpolates to exactly -43, not an ulp below).
#[inline]
pub(crate) fn lerp(y0: f64, y1: f64, t: f64) -> f64 {
    // max/min rather than `clamp`, which would assert on its bounds.
    ((1.0 - t) * y0 + t * y1).max(y0.min(y1)).min(y0.max(y1))
}

/// [`lerp`] for finite `y0`, `y1` and `t` and no `-0.0` among `y0`, `y1`, with comparisons
/// instead of `f64::max` and `f64::min` (whose NaN handling keeps a row's loop from
/// vectorising): the same bits. Without NaN the two differ only in which zero they return
/// between `-0.0` and `+0.0`, and with no `-0.0` among the inputs none arises (the products and
/// their sum are `+0.0` where they are zero).
#[inline]
fn lerp_finite(y0: f64, y1: f64, t: f64) -> f64 {
    let r = (1.0 - t) * y0 + t * y1;
    let (lo, hi) = if y0 < y1 { (y0, y1) } else { (y1, y0) };
    let r = if r < lo { lo } else { r };
    if r > hi { hi } else { r }
}

/// Makes `v` `n` values long, keeping its values when it is (a row refilled at each speed
/// keeps its length, so this writes nothing then).
#[inline]
fn set_len(v: &mut Vec<f64>, n: usize) {
    if v.len() != n {
        v.clear();
        v.resize(n, 0.0);
    }
}

/// Applies the out-of-grid policy to one coordinate.
#[inline]
fn resolve(axis: &[f64], name: &'static str, v: f64, policy: OutOfGrid) -> Result<f64, Error> {
    let (min, max) = (axis[0], axis[axis.len() - 1]);
    if v >= min && v <= max {
        return Ok(v);
    }
    match policy {
        OutOfGrid::Clamp if !v.is_nan() => Ok(v.clamp(min, max)),
        _ => Err(Error::OutOfGrid {
            axis: name,
            value: v,
            min,
            max,
        }),
    }
}

impl Curve1d {
    /// Builds a curve through `(x[i], y[i])`, validating the data.
    ///
    /// # Errors
    /// [`Error::GridTooShort`], [`Error::GridNotFinite`], [`Error::GridNotIncreasing`]
    /// or [`Error::GridShape`], naming the field (`x` or `y`) and the index.
    pub fn new(x: Vec<f64>, y: Vec<f64>, out_of_grid: OutOfGrid) -> Result<Self, Error> {
        check_axis("x", &x)?;
        if y.len() != x.len() {
            return Err(Error::GridShape {
                field: "y".to_owned(),
                expected: x.len(),
                found: y.len(),
                reason: "one value per x point",
            });
        }
        check_finite("y", &y)?;
        Ok(Self { x, y, out_of_grid })
    }

    /// The abscissae, strictly increasing.
    #[must_use]
    pub fn x(&self) -> &[f64] {
        &self.x
    }

    /// The values at the abscissae.
    #[must_use]
    pub fn y(&self) -> &[f64] {
        &self.y
    }

    /// The out-of-grid policy.
    #[must_use]
    pub fn out_of_grid(&self) -> OutOfGrid {
        self.out_of_grid
    }

    /// The curve at `x` by linear interpolation, honouring the out-of-grid policy.
    ///
    /// # Errors
    /// [`Error::OutOfGrid`] if `x` is outside the axis (or NaN) under [`OutOfGrid::Error`].
    pub fn eval(&self, x: f64) -> Result<f64, Error> {
        let x = resolve(&self.x, "x", x, self.out_of_grid)?;
        Ok(self.view().eval_clamped(x))
    }

    /// The curve at `x`, clamping `x` to the axis range whatever the policy.
    #[must_use]
    pub fn eval_clamped(&self, x: f64) -> f64 {
        self.view().eval_clamped(x)
    }

    /// A borrowed, infallible view for hot loops.
    #[must_use]
    pub fn view(&self) -> CurveView<'_> {
        CurveView {
            x: &self.x,
            y: &self.y,
        }
    }

    /// The smallest value.
    #[must_use]
    pub fn min_y(&self) -> f64 {
        self.y.iter().copied().fold(f64::INFINITY, f64::min)
    }

    /// The largest value.
    #[must_use]
    pub fn max_y(&self) -> f64 {
        self.y.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    }

    /// Whether `[lo, hi]` lies within the axis range, or the policy is
    /// [`OutOfGrid::Clamp`] (so any coordinate evaluates).
    pub(crate) fn covers(&self, lo: f64, hi: f64) -> bool {
        self.out_of_grid == OutOfGrid::Clamp || axis_covers(&self.x, lo, hi)
    }
}

/// Whether the closed range `[lo, hi]` lies within the axis range, allowing
/// a relative slack of 1e-9 for values written with rounding.
pub(crate) fn axis_covers(axis: &[f64], lo: f64, hi: f64) -> bool {
    let (min, max) = (axis[0], axis[axis.len() - 1]);
    let slack = 1e-9 * (max - min);
    min <= lo + slack && max >= hi - slack
}

/// A borrowed piecewise-linear curve with no error path: coordinates outside
/// the axis are clamped. Only obtained from validated data (at least two
/// strictly increasing finite points and as many finite values), so evaluation
/// never fails.
#[derive(Debug, Clone, Copy)]
pub struct CurveView<'a> {
    x: &'a [f64],
    y: &'a [f64],
}

impl<'a> CurveView<'a> {
    /// Pairs a validated axis with values computed from validated data
    /// (same length); crate-internal so the invariant cannot be broken.
    #[inline]
    pub(crate) fn from_parts(x: &'a [f64], y: &'a [f64]) -> Self {
        debug_assert!(x.len() >= 2 && x.len() == y.len());
        Self { x, y }
    }

    /// The abscissae.
    #[must_use]
    pub fn x(&self) -> &'a [f64] {
        self.x
    }

    /// The values.
    #[must_use]
    pub fn y(&self) -> &'a [f64] {
        self.y
    }

    /// Linear interpolation at `x`, clamped to the axis range.
    #[inline]
    #[must_use]
    pub fn eval_clamped(&self, x: f64) -> f64 {
        let n = self.x.len();
        let x = x.clamp(self.x[0], self.x[n - 1]);
        let j = segment(self.x, x);
        lerp(
            self.y[j],
            self.y[j + 1],
            weight(self.x[j], self.x[j + 1], x),
        )
    }
}

/// A bilinearly interpolated map `z(x, y)` on a rectilinear grid.
///
/// The values are row-major: `z[i * y.len() + j]` is the value at `(x[i], y[j])`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Map2dRaw")]
pub struct Map2d {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    out_of_grid: OutOfGrid,
    /// Whether some value is `-0.0` (then rows are interpolated by [`lerp`] itself; see
    /// [`Map2d::fill_row_at_x_clamped`]). Follows from `z`.
    #[serde(skip_serializing)]
    negative_zero: bool,
}

/// The unvalidated file form of [`Map2d`].
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Map2dRaw {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    #[serde(default)]
    out_of_grid: OutOfGrid,
}

impl TryFrom<Map2dRaw> for Map2d {
    type Error = Error;
    fn try_from(raw: Map2dRaw) -> Result<Self, Error> {
        Self::new(raw.x, raw.y, raw.z, raw.out_of_grid)
    }
}

impl Map2dRaw {
    /// Validates, naming `field` in any error.
    pub(crate) fn validate_as(self, field: &str) -> Result<Map2d, Error> {
        Map2d::try_from(self).map_err(|e| e.within(field))
    }
}

impl Map2d {
    /// Builds a map from its axes and row-major values, validating the data.
    ///
    /// # Errors
    /// [`Error::GridTooShort`], [`Error::GridNotFinite`], [`Error::GridNotIncreasing`]
    /// or [`Error::GridShape`], naming the field (`x`, `y` or `z`) and the index.
    pub fn new(
        x: Vec<f64>,
        y: Vec<f64>,
        z: Vec<f64>,
        out_of_grid: OutOfGrid,
    ) -> Result<Self, Error> {
        check_axis("x", &x)?;
        check_axis("y", &y)?;
        let expected = x.len() * y.len();
        if z.len() != expected {
            return Err(Error::GridShape {
                field: "z".to_owned(),
                expected,
                found: z.len(),
                reason: "x.len() * y.len(), row-major",
            });
        }
        check_finite("z", &z)?;
        let negative_zero = z.iter().any(|v| v.to_bits() == (-0.0f64).to_bits());
        Ok(Self {
            x,
            y,
            z,
            out_of_grid,
            negative_zero,
        })
    }

    /// Builds a map by evaluating `f(x, y)` at every node.
    ///
    /// # Errors
    /// As [`Map2d::new`]; a non-finite `f` value is reported with its index in `z`.
    pub fn from_fn(
        x: Vec<f64>,
        y: Vec<f64>,
        out_of_grid: OutOfGrid,
        f: impl Fn(f64, f64) -> f64,
    ) -> Result<Self, Error> {
        let z = x
            .iter()
            .flat_map(|&xi| y.iter().map(move |&yj| (xi, yj)))
            .map(|(xi, yj)| f(xi, yj))
            .collect();
        Self::new(x, y, z, out_of_grid)
    }

    /// The first axis, strictly increasing.
    #[must_use]
    pub fn x(&self) -> &[f64] {
        &self.x
    }

    /// The second axis, strictly increasing.
    #[must_use]
    pub fn y(&self) -> &[f64] {
        &self.y
    }

    /// The row-major values.
    #[must_use]
    pub fn z(&self) -> &[f64] {
        &self.z
    }

    /// The out-of-grid policy.
    #[must_use]
    pub fn out_of_grid(&self) -> OutOfGrid {
        self.out_of_grid
    }

    /// The value at node `(x[i], y[j])`, or `None` outside the grid.
    #[must_use]
    pub fn node(&self, i: usize, j: usize) -> Option<f64> {
        if i < self.x.len() && j < self.y.len() {
            self.z.get(i * self.y.len() + j).copied()
        } else {
            None
        }
    }

    /// Row `i` (fixed `x[i]`) as a curve over the `y` axis, or `None` if `i` is out of range.
    #[must_use]
    pub fn row(&self, i: usize) -> Option<CurveView<'_>> {
        let n = self.y.len();
        self.z
            .get(i * n..(i + 1) * n)
            .map(|values| CurveView::from_parts(&self.y, values))
    }

    /// The map at `(x, y)` by bilinear interpolation, honouring the out-of-grid policy.
    ///
    /// # Errors
    /// [`Error::OutOfGrid`] naming the axis if `x` or `y` is outside (or NaN)
    /// under [`OutOfGrid::Error`].
    pub fn eval(&self, x: f64, y: f64) -> Result<f64, Error> {
        let x = resolve(&self.x, "x", x, self.out_of_grid)?;
        let y = resolve(&self.y, "y", y, self.out_of_grid)?;
        Ok(self.eval_clamped(x, y))
    }

    /// The map at `(x, y)`, clamping both coordinates to the grid whatever the policy.
    #[must_use]
    pub fn eval_clamped(&self, x: f64, y: f64) -> f64 {
        let (nx, ny) = (self.x.len(), self.y.len());
        let x = x.clamp(self.x[0], self.x[nx - 1]);
        let y = y.clamp(self.y[0], self.y[ny - 1]);
        let i = segment(&self.x, x);
        let j = segment(&self.y, y);
        let tx = weight(self.x[i], self.x[i + 1], x);
        let ty = weight(self.y[j], self.y[j + 1], y);
        let lo = i * ny + j;
        let hi = lo + ny;
        lerp(
            lerp(self.z[lo], self.z[lo + 1], ty),
            lerp(self.z[hi], self.z[hi + 1], ty),
            tx,
        )
    }

    /// The map along `y` at a fixed `x` (linear in `x` between rows), as a curve
    /// with the map's `y` axis and out-of-grid policy.
    ///
    /// # Errors
    /// [`Error::OutOfGrid`] if `x` is outside under [`OutOfGrid::Error`].
    pub fn at_x(&self, x: f64) -> Result<Curve1d, Error> {
        let mut values = vec![0.0; self.y.len()];
        self.fill_row_at_x(x, &mut values)?;
        Ok(Curve1d {
            x: self.y.clone(),
            y: values,
            out_of_grid: self.out_of_grid,
        })
    }

    /// Writes the values along `y` at a fixed `x` into `out` (resized to `y.len()`).
    pub(crate) fn fill_row_at_x(&self, x: f64, out: &mut Vec<f64>) -> Result<(), Error> {
        let x = resolve(&self.x, "x", x, self.out_of_grid)?;
        self.fill_row_at_x_clamped(x, out);
        Ok(())
    }

    /// As [`Map2d::fill_row_at_x`], clamping `x` to the axis whatever the policy.
    pub(crate) fn fill_row_at_x_clamped(&self, x: f64, out: &mut Vec<f64>) {
        let x = x.clamp(self.x[0], self.x[self.x.len() - 1]);
        let i = segment(&self.x, x);
        self.fill_row_in_segment(i, weight(self.x[i], self.x[i + 1], x), out);
    }

    /// [`Map2d::fill_row_at_x_clamped`] at weight `t` in the segment `i` of the `x` axis (the
    /// segment and weight of the clamped `x`, [`segment`] and [`weight`]'s), found by a caller
    /// that places one speed on several maps with the same axis. `i` must be a segment
    /// (`i + 1 < x.len()`).
    pub(crate) fn fill_row_in_segment(&self, i: usize, t: f64, out: &mut Vec<f64>) {
        let ny = self.y.len();
        let (lo, hi) = (
            &self.z[i * ny..(i + 1) * ny],
            &self.z[(i + 1) * ny..(i + 2) * ny],
        );
        out.clear();
        if self.negative_zero {
            out.extend(lo.iter().zip(hi).map(|(&a, &b)| lerp(a, b, t)));
        } else {
            out.extend(lo.iter().zip(hi).map(|(&a, &b)| lerp_finite(a, b, t)));
        }
    }

    /// [`Map2d::fill_row_in_segment`] of this map into `out` and of `other`, a map with the same
    /// axes, into `other_out`, in one pass: the same values.
    pub(crate) fn fill_rows_in_segment(
        &self,
        other: &Self,
        i: usize,
        t: f64,
        out: &mut Vec<f64>,
        other_out: &mut Vec<f64>,
    ) {
        let ny = self.y.len();
        if self.negative_zero || other.negative_zero || other.z.len() != self.z.len() {
            self.fill_row_in_segment(i, t, out);
            other.fill_row_in_segment(i, t, other_out);
            return;
        }
        let (a0, a1) = (
            &self.z[i * ny..(i + 1) * ny],
            &self.z[(i + 1) * ny..(i + 2) * ny],
        );
        let (b0, b1) = (
            &other.z[i * ny..(i + 1) * ny],
            &other.z[(i + 1) * ny..(i + 2) * ny],
        );
        set_len(out, ny);
        set_len(other_out, ny);
        for ((o, p), ((&a0, &a1), (&b0, &b1))) in out
            .iter_mut()
            .zip(other_out.iter_mut())
            .zip(a0.iter().zip(a1).zip(b0.iter().zip(b1)))
        {
            *o = lerp_finite(a0, a1, t);
            *p = lerp_finite(b0, b1, t);
        }
    }

    /// [`Map2d::fill_row_in_segment`] into `out` (zeros if `zero`) and `y_j - out_j` into
    /// `net`, in one pass: the same values as the row, zeroed, then the differences.
    pub(crate) fn fill_row_and_net_in_segment(
        &self,
        i: usize,
        t: f64,
        zero: bool,
        out: &mut Vec<f64>,
        net: &mut Vec<f64>,
    ) {
        let ny = self.y.len();
        let (lo, hi) = (
            &self.z[i * ny..(i + 1) * ny],
            &self.z[(i + 1) * ny..(i + 2) * ny],
        );
        set_len(out, ny);
        set_len(net, ny);
        let pairs = out.iter_mut().zip(net.iter_mut()).zip(&self.y);
        if zero {
            for ((o, d), &y) in pairs {
                *o = 0.0;
                *d = y - 0.0;
            }
        } else if self.negative_zero {
            for (((o, d), &y), (&a, &b)) in pairs.zip(lo.iter().zip(hi)) {
                *o = lerp(a, b, t);
                *d = y - *o;
            }
        } else {
            for (((o, d), &y), (&a, &b)) in pairs.zip(lo.iter().zip(hi)) {
                *o = lerp_finite(a, b, t);
                *d = y - *o;
            }
        }
    }

    /// The smallest value.
    #[must_use]
    pub fn min_z(&self) -> f64 {
        self.z.iter().copied().fold(f64::INFINITY, f64::min)
    }

    /// Whether `[lo, hi]` lies within the `x` axis, or the policy is [`OutOfGrid::Clamp`].
    pub(crate) fn covers_x(&self, lo: f64, hi: f64) -> bool {
        self.out_of_grid == OutOfGrid::Clamp || axis_covers(&self.x, lo, hi)
    }

    /// Whether `[lo, hi]` lies within the `y` axis, or the policy is [`OutOfGrid::Clamp`].
    pub(crate) fn covers_y(&self, lo: f64, hi: f64) -> bool {
        self.out_of_grid == OutOfGrid::Clamp || axis_covers(&self.y, lo, hi)
    }

    /// Checks every value is `>= 0`, naming the field and node otherwise.
    pub(crate) fn check_non_negative(&self, field: &str) -> Result<(), Error> {
        match self.z.iter().position(|&v| v < 0.0) {
            Some(k) => Err(Error::InvalidValue {
                field: format!(
                    "{field}.z[{k}] (x = {}, y = {})",
                    self.x[k / self.y.len()],
                    self.y[k % self.y.len()]
                ),
                value: self.z[k],
                allowed: ">= 0",
            }),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve() -> Curve1d {
        Curve1d::new(vec![0.0, 1.0, 3.0], vec![1.0, 3.0, 2.0], OutOfGrid::Error).unwrap()
    }

    #[test]
    fn curve_interpolates_linearly() {
        let c = curve();
        assert_eq!(c.eval(0.0).unwrap(), 1.0);
        assert_eq!(c.eval(0.5).unwrap(), 2.0);
        assert_eq!(c.eval(1.0).unwrap(), 3.0);
        assert_eq!(c.eval(2.0).unwrap(), 2.5);
        assert_eq!(c.eval(3.0).unwrap(), 2.0);
    }

    #[test]
    fn curve_out_of_grid_error_names_axis_value_and_range() {
        let err = curve().eval(3.5).unwrap_err();
        assert!(
            matches!(err, Error::OutOfGrid { axis: "x", value, min, max }
            if value == 3.5 && min == 0.0 && max == 3.0)
        );
        assert_eq!(err.to_string(), "x = 3.5 is outside the grid range [0, 3]");
        assert!(curve().eval(f64::NAN).is_err());
    }

    #[test]
    fn curve_clamp_policy_extends_edges() {
        let c = Curve1d::new(vec![0.0, 1.0], vec![1.0, 3.0], OutOfGrid::Clamp).unwrap();
        assert_eq!(c.eval(-1.0).unwrap(), 1.0);
        assert_eq!(c.eval(5.0).unwrap(), 3.0);
        assert!(c.eval(f64::NAN).is_err());
    }

    #[test]
    fn curve_rejects_bad_data() {
        let e = Curve1d::new(vec![0.0], vec![1.0], OutOfGrid::Error).unwrap_err();
        assert!(matches!(e, Error::GridTooShort { ref field, len: 1 } if field == "x"));
        let e = Curve1d::new(vec![0.0, 2.0, 1.0], vec![1.0; 3], OutOfGrid::Error).unwrap_err();
        assert!(matches!(e, Error::GridNotIncreasing { index: 2, .. }));
        assert_eq!(
            e.to_string(),
            "`x`[2]: axis must be strictly increasing, but 1 follows 2"
        );
        let e = Curve1d::new(vec![0.0, 1.0], vec![1.0, f64::NAN], OutOfGrid::Error).unwrap_err();
        assert!(matches!(e, Error::GridNotFinite { ref field, index: 1, .. } if field == "y"));
        let e = Curve1d::new(vec![0.0, 1.0], vec![1.0], OutOfGrid::Error).unwrap_err();
        assert!(matches!(
            e,
            Error::GridShape {
                expected: 2,
                found: 1,
                ..
            }
        ));
    }

    proptest::proptest! {
        /// The comparison form is `lerp` bit for bit on finite values without `-0.0` (ties,
        /// zeros, opposite signs and the nodes included).
        #[test]
        fn the_comparison_lerp_is_lerp(
            y0 in proptest::prop_oneof![-1e3..1e3f64, proptest::strategy::Just(0.0), proptest::strategy::Just(1.0)],
            y1 in proptest::prop_oneof![-1e3..1e3f64, proptest::strategy::Just(0.0), proptest::strategy::Just(-1.0)],
            t in proptest::prop_oneof![0.0..=1.0f64, proptest::strategy::Just(0.0), proptest::strategy::Just(1.0)],
        ) {
            for (a, b) in [(y0, y1), (y0, y0), (y1, y1), (y0, -y0)] {
                let (a, b) = (a + 0.0, b + 0.0); // -0.0 + 0.0 is +0.0
                proptest::prop_assert_eq!(lerp_finite(a, b, t).to_bits(), lerp(a, b, t).to_bits());
            }
        }
    }

    #[test]
    fn fused_rows_are_the_rows_bit_for_bit() {
        // Values that round differently in each lerp, and a map with a negative zero.
        let z: Vec<f64> = (0..12).map(|k| 0.1 * f64::from(k * k) - 1.3).collect();
        let plain = Map2d::new(
            vec![0.0, 0.7, 2.0],
            vec![0.0, 1.0, 2.5, 4.0],
            z.clone(),
            OutOfGrid::Clamp,
        )
        .unwrap();
        let mut zn = z.clone();
        zn[5] = -0.0;
        let signed = Map2d::new(
            vec![0.0, 0.7, 2.0],
            vec![0.0, 1.0, 2.5, 4.0],
            zn,
            OutOfGrid::Clamp,
        )
        .unwrap();
        let other = Map2d::new(
            vec![0.0, 0.7, 2.0],
            vec![0.0, 1.0, 2.5, 4.0],
            z.iter().map(|v| 3.0 * v + 0.01).collect(),
            OutOfGrid::Clamp,
        )
        .unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for m in [&plain, &signed] {
            for (i, t) in [(0, 0.0), (0, 0.3), (1, 0.77), (1, 1.0)] {
                let (mut a, mut b, mut fa, mut fb) =
                    (Vec::new(), Vec::new(), Vec::new(), Vec::new());
                m.fill_row_in_segment(i, t, &mut a);
                other.fill_row_in_segment(i, t, &mut b);
                m.fill_rows_in_segment(&other, i, t, &mut fa, &mut fb);
                assert_eq!((bits(&fa), bits(&fb)), (bits(&a), bits(&b)), "{i} {t}");
                for zero in [false, true] {
                    let mut row = a.clone();
                    if zero {
                        row.iter_mut().for_each(|l| *l = 0.0);
                    }
                    let net: Vec<f64> = m.y().iter().zip(&row).map(|(y, l)| y - l).collect();
                    let (mut fr, mut fnet) = (vec![7.0; 2], Vec::new());
                    m.fill_row_and_net_in_segment(i, t, zero, &mut fr, &mut fnet);
                    assert_eq!(
                        (bits(&fr), bits(&fnet)),
                        (bits(&row), bits(&net)),
                        "{i} {t} {zero}"
                    );
                }
            }
        }
    }

    #[test]
    fn a_row_of_a_map_with_a_negative_zero_takes_lerp() {
        let m = Map2d::new(
            vec![0.0, 1.0],
            vec![0.0, 1.0],
            vec![-0.0, 1.0, 0.0, 2.0],
            OutOfGrid::Clamp,
        )
        .unwrap();
        assert!(m.negative_zero);
        assert!(!map().negative_zero);
        let mut row = Vec::new();
        m.fill_row_at_x_clamped(0.5, &mut row);
        assert_eq!(row, vec![lerp(-0.0, 0.0, 0.5), lerp(1.0, 2.0, 0.5)]);
    }

    fn map() -> Map2d {
        // z = x + 10 y on a 3 x 2 grid.
        Map2d::from_fn(
            vec![0.0, 1.0, 2.0],
            vec![0.0, 1.0],
            OutOfGrid::Error,
            |x, y| x + 10.0 * y,
        )
        .unwrap()
    }

    #[test]
    fn map_is_row_major_and_bilinear() {
        let m = map();
        assert_eq!(m.z(), &[0.0, 10.0, 1.0, 11.0, 2.0, 12.0]);
        assert_eq!(m.node(2, 1), Some(12.0));
        assert_eq!(m.node(3, 0), None);
        assert!((m.eval(1.5, 0.25).unwrap() - 4.0).abs() < 1e-12);
        assert_eq!(m.eval(2.0, 1.0).unwrap(), 12.0);
        let row = m.at_x(0.5).unwrap();
        assert_eq!(row.y(), &[0.5, 10.5]);
        assert_eq!(m.row(1).unwrap().y(), &[1.0, 11.0]);
        assert!(m.row(3).is_none());
    }

    #[test]
    fn map_out_of_grid_names_axis() {
        let e = map().eval(1.0, 2.0).unwrap_err();
        assert!(matches!(e, Error::OutOfGrid { axis: "y", .. }));
        assert!(map().at_x(-0.1).is_err());
    }

    #[test]
    fn map_rejects_bad_shape() {
        let e = Map2d::new(
            vec![0.0, 1.0],
            vec![0.0, 1.0],
            vec![0.0; 3],
            OutOfGrid::Error,
        )
        .unwrap_err();
        assert!(matches!(
            e,
            Error::GridShape {
                expected: 4,
                found: 3,
                ..
            }
        ));
        let e = Map2d::new(
            vec![0.0, 1.0],
            vec![1.0, 1.0],
            vec![0.0; 4],
            OutOfGrid::Error,
        )
        .unwrap_err();
        assert!(matches!(e, Error::GridNotIncreasing { ref field, .. } if field == "y"));
    }

    #[test]
    fn ron_round_trip_and_validation_on_load() {
        let m = map();
        let text = ron::to_string(&m).unwrap();
        let back: Map2d = ron::from_str(&text).unwrap();
        assert_eq!(back, m);
        let c: Curve1d = ron::from_str("(x: [0.0, 1.0], y: [2.0, 3.0])").unwrap();
        assert_eq!(c.out_of_grid(), OutOfGrid::Error);
        let bad = ron::from_str::<Curve1d>("(x: [1.0, 0.0], y: [2.0, 3.0])").unwrap_err();
        assert!(bad.to_string().contains("`x`[1]"), "{bad}");
        let unknown =
            ron::from_str::<Curve1d>("(x: [0.0, 1.0], y: [2.0, 3.0], extra: 1)").unwrap_err();
        assert!(unknown.to_string().contains("extra"), "{unknown}");
    }

    #[test]
    fn error_paths_nest() {
        let e = Curve1d::new(vec![0.0], vec![0.0], OutOfGrid::Error)
            .unwrap_err()
            .within("max_torque_nm");
        assert_eq!(
            e.to_string(),
            "`max_torque_nm.x`: needs at least 2 points, found 1"
        );
    }
}
