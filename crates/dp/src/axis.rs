//! State and control axes.

use serde::{Deserialize, Serialize};

use crate::DpError;

/// Whether an axis is interpolated or taken literally.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum AxisKind {
    /// A real interval sampled at grid points; the cost-to-go is interpolated between them, and
    /// the model may shift the bounds per stage ([`Model::state_bounds`](crate::Model::state_bounds),
    /// [`Model::control_bounds`](crate::Model::control_bounds)).
    Continuous,
    /// A finite set of exact values (a gear, a clutch state): never interpolated, never rescaled.
    /// A next state must equal one of the values exactly, or the transition is infeasible.
    Categorical,
}

/// One dimension of the state or control space.
///
/// The state space is the product of the state axes and the control space the product of the
/// control axes. Build axes with [`Axis::uniform`], [`Axis::grid`] or [`Axis::categorical`]; each
/// constructor validates its input.
///
/// Serialised as its constructor call (`{"type": "uniform", "name": ..., "lo": ..., "hi": ...,
/// "n": ...}`, `grid` with `points`, `categorical` with `values`); deserialising validates like
/// the constructors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "AxisSpec", into = "AxisSpec")]
pub struct Axis {
    name: String,
    kind: AxisKind,
    points: Vec<f64>,
    uniform: bool,
}

impl Axis {
    /// A continuous axis of `n` equidistant points from `lo` to `hi` (O(1) lookup).
    ///
    /// `n = 1` needs `lo == hi` (a fixed value); `n >= 2` needs `lo < hi`.
    ///
    /// # Errors
    /// [`DpError::TooFewPoints`] for `n = 0`, [`DpError::NonFinite`] for a NaN or infinite bound,
    /// [`DpError::BadBounds`] for bounds out of order.
    pub fn uniform(name: impl Into<String>, lo: f64, hi: f64, n: usize) -> Result<Self, DpError> {
        let name = name.into();
        if n == 0 {
            return Err(DpError::TooFewPoints {
                axis: name,
                got: 0,
                min: 1,
            });
        }
        check_finite(&name, "lo", lo)?;
        check_finite(&name, "hi", hi)?;
        if n == 1 && lo != hi {
            return Err(DpError::BadBounds {
                axis: name,
                lo,
                hi,
                reason: "a one-point axis needs lo == hi",
            });
        }
        if n >= 2 && lo >= hi {
            return Err(DpError::BadBounds {
                axis: name,
                lo,
                hi,
                reason: "lo must be below hi",
            });
        }
        let points = uniform_points(lo, hi, n);
        Ok(Self {
            name,
            kind: AxisKind::Continuous,
            points,
            uniform: true,
        })
    }

    /// A continuous axis on an arbitrary strictly increasing grid (binary-search lookup).
    ///
    /// # Errors
    /// [`DpError::TooFewPoints`] for an empty grid, [`DpError::NonFinite`] for a NaN or infinite
    /// point, [`DpError::NotIncreasing`] for a grid that does not strictly increase.
    pub fn grid(name: impl Into<String>, points: Vec<f64>) -> Result<Self, DpError> {
        let name = name.into();
        check_points(&name, &points)?;
        Ok(Self {
            name,
            kind: AxisKind::Continuous,
            points,
            uniform: false,
        })
    }

    /// A categorical axis: the exact values it can take (e.g. `[0.0, 1.0, 2.0]` for neutral,
    /// first and second gear), strictly increasing.
    ///
    /// # Errors
    /// As for [`Axis::grid`].
    pub fn categorical(name: impl Into<String>, values: Vec<f64>) -> Result<Self, DpError> {
        let name = name.into();
        check_points(&name, &values)?;
        Ok(Self {
            name,
            kind: AxisKind::Categorical,
            points: values,
            uniform: false,
        })
    }

    /// The axis name, used in errors and recorded trajectories.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Continuous or categorical.
    pub fn kind(&self) -> AxisKind {
        self.kind
    }

    /// Number of points (grid nodes or categories).
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Always false: constructors reject empty axes. Present for API symmetry with `len`.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The points at the axis' own bounds (stages whose bounds the model does not change).
    pub fn points(&self) -> &[f64] {
        &self.points
    }

    /// Lowest point.
    pub fn lo(&self) -> f64 {
        self.points.first().copied().unwrap_or(f64::NAN)
    }

    /// Highest point.
    pub fn hi(&self) -> f64 {
        self.points.last().copied().unwrap_or(f64::NAN)
    }

    /// True for an equidistant continuous axis.
    pub fn is_uniform(&self) -> bool {
        self.uniform
    }

    /// True for a categorical axis.
    pub fn is_categorical(&self) -> bool {
        self.kind == AxisKind::Categorical
    }
}

/// Number of continuous (interpolated) axes among `axes`.
pub(crate) fn continuous_count(axes: &[Axis]) -> usize {
    axes.iter().filter(|a| !a.is_categorical()).count()
}

impl Axis {
    /// Writes the points of this axis rescaled to `[lo, hi]` into `out` (length [`Axis::len`]).
    ///
    /// The shape (relative spacing) is kept; at the axis' own bounds the points are copied exactly.
    /// Categorical axes are never rescaled.
    pub(crate) fn write_points(&self, lo: f64, hi: f64, out: &mut [f64]) {
        let own_lo = self.lo();
        let own_hi = self.hi();
        if self.kind == AxisKind::Categorical || (lo == own_lo && hi == own_hi) {
            out.copy_from_slice(&self.points);
            return;
        }
        let n = self.points.len();
        if n == 1 {
            if let Some(o) = out.first_mut() {
                *o = lo;
            }
            return;
        }
        if self.uniform {
            fill_uniform(lo, hi, out);
        } else {
            let scale = (hi - lo) / (own_hi - own_lo);
            for (o, &p) in out.iter_mut().zip(&self.points) {
                *o = lo + (p - own_lo) * scale;
            }
            // Keep the ends exact so that a state at a bound stays on the grid.
            if let Some(o) = out.first_mut() {
                *o = lo;
            }
            if let Some(o) = out.last_mut() {
                *o = hi;
            }
        }
    }
}

/// The serialised form of an [`Axis`]: its constructor and arguments.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
enum AxisSpec {
    Uniform {
        name: String,
        lo: f64,
        hi: f64,
        n: usize,
    },
    Grid {
        name: String,
        points: Vec<f64>,
    },
    Categorical {
        name: String,
        values: Vec<f64>,
    },
}

impl TryFrom<AxisSpec> for Axis {
    type Error = DpError;
    fn try_from(spec: AxisSpec) -> Result<Self, DpError> {
        match spec {
            AxisSpec::Uniform { name, lo, hi, n } => Axis::uniform(name, lo, hi, n),
            AxisSpec::Grid { name, points } => Axis::grid(name, points),
            AxisSpec::Categorical { name, values } => Axis::categorical(name, values),
        }
    }
}

impl From<Axis> for AxisSpec {
    fn from(a: Axis) -> Self {
        match (a.kind, a.uniform) {
            (AxisKind::Categorical, _) => AxisSpec::Categorical {
                name: a.name,
                values: a.points,
            },
            (AxisKind::Continuous, true) => AxisSpec::Uniform {
                lo: a.lo(),
                hi: a.hi(),
                n: a.points.len(),
                name: a.name,
            },
            (AxisKind::Continuous, false) => AxisSpec::Grid {
                name: a.name,
                points: a.points,
            },
        }
    }
}

fn check_finite(axis: &str, field: &str, value: f64) -> Result<(), DpError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(DpError::NonFinite {
            axis: axis.to_owned(),
            field: field.to_owned(),
            value,
        })
    }
}

fn check_points(axis: &str, points: &[f64]) -> Result<(), DpError> {
    if points.is_empty() {
        return Err(DpError::TooFewPoints {
            axis: axis.to_owned(),
            got: 0,
            min: 1,
        });
    }
    for (i, &p) in points.iter().enumerate() {
        check_finite(axis, &format!("point {i}"), p)?;
    }
    for (i, w) in points.windows(2).enumerate() {
        if let [a, b] = *w
            && b <= a
        {
            return Err(DpError::NotIncreasing {
                axis: axis.to_owned(),
                index: i + 1,
                value: b,
                previous: a,
            });
        }
    }
    Ok(())
}

fn uniform_points(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let mut v = vec![0.0; n];
    if n == 1 {
        v[0] = lo;
    } else {
        fill_uniform(lo, hi, &mut v);
    }
    v
}

/// `lo + i (hi - lo) / (n - 1)`, with both ends exact. Needs `out.len() >= 2`.
pub(crate) fn fill_uniform(lo: f64, hi: f64, out: &mut [f64]) {
    let n = out.len();
    if n < 2 {
        if let Some(o) = out.first_mut() {
            *o = lo;
        }
        return;
    }
    let last = (n - 1) as f64;
    for (i, o) in out.iter_mut().enumerate() {
        // Convex combination: exact at both ends and monotone.
        let t = i as f64 / last;
        *o = lo * (1.0 - t) + hi * t;
    }
    out[n - 1] = hi;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_points_are_exact_at_the_ends() {
        let a = Axis::uniform("x", -1.0, 1.0, 5).unwrap();
        assert_eq!(a.points(), &[-1.0, -0.5, 0.0, 0.5, 1.0]);
        let mut out = [0.0; 5];
        a.write_points(0.0, 2.0, &mut out);
        assert_eq!(out, [0.0, 0.5, 1.0, 1.5, 2.0]);
    }

    #[test]
    fn grid_rescales_with_its_shape() {
        let a = Axis::grid("x", vec![0.0, 1.0, 4.0]).unwrap();
        let mut out = [0.0; 3];
        a.write_points(10.0, 18.0, &mut out);
        assert_eq!(out, [10.0, 12.0, 18.0]);
        a.write_points(0.0, 4.0, &mut out);
        assert_eq!(out, [0.0, 1.0, 4.0]);
    }

    #[test]
    fn serialised_form_round_trips_and_validates() {
        for a in [
            Axis::uniform("x", -1.0, 2.0, 7).unwrap(),
            Axis::grid("g", vec![0.0, 0.5, 3.0]).unwrap(),
            Axis::categorical("gear", vec![0.0, 1.0, 2.0]).unwrap(),
        ] {
            let spec = AxisSpec::from(a.clone());
            assert_eq!(Axis::try_from(spec).unwrap(), a);
        }
        let bad = AxisSpec::Grid {
            name: "g".into(),
            points: vec![1.0, 0.0],
        };
        assert!(matches!(
            Axis::try_from(bad),
            Err(DpError::NotIncreasing { .. })
        ));
    }

    #[test]
    fn categorical_is_never_rescaled() {
        let a = Axis::categorical("gear", vec![0.0, 1.0, 2.0]).unwrap();
        let mut out = [0.0; 3];
        a.write_points(5.0, 6.0, &mut out);
        assert_eq!(out, [0.0, 1.0, 2.0]);
        assert!(a.is_categorical());
    }
}
