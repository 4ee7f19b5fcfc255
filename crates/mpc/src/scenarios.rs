//! Empirical scenarios: recorded paths (e.g. a forecast's errors 1..H steps ahead) clustered
//! into a few weighted representatives, for a predictor's
//! [`Predictor::scenario_weights`](crate::Predictor::scenario_weights).

use serde::{Deserialize, Serialize};

use crate::MpcError;
use crate::error::setting;

/// One representative path and the share of the recorded paths it stands for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WeightedPath {
    /// The share of the paths closest to this one, in (0, 1]; a set's weights sum to 1.
    pub weight: f64,
    /// The path: the mean of its cluster, entry `i` the value `i + 1` steps ahead.
    pub path: Vec<f64>,
}

/// Lloyd iterations at most (the assignment is usually stable after a few dozen).
const MAX_ITERATIONS: usize = 200;

/// Power iterations for the first principal component.
const POWER_ITERATIONS: usize = 100;

/// Clusters `paths` (all of one length, finite) into at most `k` representatives by k-means
/// (Lloyd's algorithm, squared Euclidean distance), each with the share of the paths nearest
/// to it as its weight.
///
/// Deterministic: the initial centres are the means of `k` equal-count groups of the paths
/// sorted by their projection on the first principal component (power iteration from a
/// vector of ones), ties broken by index; a path nearest to two centres joins the first. The
/// result is sorted by that projection (the most negative first); a cluster left empty is
/// dropped, so fewer than `k` may come back. Weights sum to 1.
///
/// # Errors
/// [`MpcError::Setting`] naming `k` for 0 or more than the paths, [`MpcError::Training`]
/// naming the path for an empty set, a length that differs from the first or a value that is
/// not finite.
///
/// # Example
/// ```
/// use lifedrive_mpc::cluster_paths;
/// let paths = vec![vec![1.0, 2.0], vec![1.2, 2.2], vec![-3.0, -6.0]];
/// let centres = cluster_paths(&paths, 2)?;
/// assert_eq!(centres.len(), 2);
/// assert!((centres[0].path[0] + 3.0).abs() < 1e-12 && (centres[0].weight - 1.0 / 3.0).abs() < 1e-12);
/// assert!((centres[1].path[1] - 2.1).abs() < 1e-12);
/// # Ok::<(), lifedrive_mpc::MpcError>(())
/// ```
pub fn cluster_paths(paths: &[Vec<f64>], k: usize) -> Result<Vec<WeightedPath>, MpcError> {
    let training = |what: String, reason: &str| MpcError::Training {
        what,
        reason: reason.to_string(),
    };
    let Some(first) = paths.first() else {
        return Err(training("paths".into(), "no path to cluster"));
    };
    let h = first.len();
    if h == 0 {
        return Err(training("paths[0]".into(), "an empty path"));
    }
    for (p, path) in paths.iter().enumerate() {
        if path.len() != h {
            return Err(training(
                format!("paths[{p}]"),
                &format!("{} values, expected {h} as paths[0]", path.len()),
            ));
        }
        if let Some(i) = path.iter().position(|x| !x.is_finite()) {
            return Err(training(
                format!("paths[{p}][{i}]"),
                &format!("{} is not finite", path[i]),
            ));
        }
    }
    if k == 0 || k > paths.len() {
        return Err(setting(
            "k",
            k,
            format!("1..={} clusters (the paths given)", paths.len()),
        ));
    }
    let n = paths.len() as f64;
    let mut mean = vec![0.0; h];
    for path in paths {
        for (m, x) in mean.iter_mut().zip(path) {
            *m += x / n;
        }
    }
    // The covariance and its leading eigenvector.
    let mut cov = vec![0.0; h * h];
    for path in paths {
        for i in 0..h {
            let di = path[i] - mean[i];
            for j in 0..h {
                cov[i * h + j] += di * (path[j] - mean[j]);
            }
        }
    }
    let mut dir = vec![1.0; h];
    for _ in 0..POWER_ITERATIONS {
        let next: Vec<f64> = (0..h)
            .map(|i| (0..h).map(|j| cov[i * h + j] * dir[j]).sum())
            .collect();
        let norm = next.iter().map(|x| x * x).sum::<f64>().sqrt();
        if !(norm > 0.0 && norm.is_finite()) {
            break;
        }
        dir = next.iter().map(|x| x / norm).collect();
    }
    let project = |p: &[f64]| -> f64 {
        p.iter()
            .zip(&mean)
            .zip(&dir)
            .map(|((x, m), d)| (x - m) * d)
            .sum()
    };
    let mut order: Vec<(f64, usize)> = paths
        .iter()
        .enumerate()
        .map(|(i, p)| (project(p), i))
        .collect();
    order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut assign = vec![0usize; paths.len()];
    for (rank, &(_, i)) in order.iter().enumerate() {
        assign[i] = rank * k / paths.len();
    }
    let mut centres = vec![vec![0.0; h]; k];
    let mut counts = vec![0usize; k];
    update_centres(paths, &assign, &mut centres, &mut counts);
    for _ in 0..MAX_ITERATIONS {
        let mut changed = false;
        for (p, a) in paths.iter().zip(assign.iter_mut()) {
            let mut best = (f64::INFINITY, *a);
            for (c, centre) in centres.iter().enumerate() {
                if counts[c] == 0 {
                    continue;
                }
                let d: f64 = p.iter().zip(centre).map(|(x, y)| (x - y) * (x - y)).sum();
                if d < best.0 {
                    best = (d, c);
                }
            }
            if best.1 != *a {
                *a = best.1;
                changed = true;
            }
        }
        if !changed {
            break;
        }
        update_centres(paths, &assign, &mut centres, &mut counts);
    }
    let mut out: Vec<WeightedPath> = centres
        .into_iter()
        .zip(counts)
        .filter(|(_, c)| *c > 0)
        .map(|(path, c)| WeightedPath {
            weight: c as f64 / n,
            path,
        })
        .collect();
    out.sort_by(|a, b| project(&a.path).total_cmp(&project(&b.path)));
    Ok(out)
}

/// Each centre the mean of the paths assigned to it (a centre with none keeps its place).
fn update_centres(
    paths: &[Vec<f64>],
    assign: &[usize],
    centres: &mut [Vec<f64>],
    counts: &mut [usize],
) {
    counts.iter_mut().for_each(|c| *c = 0);
    for &a in assign {
        counts[a] += 1;
    }
    for (c, centre) in centres.iter_mut().enumerate() {
        if counts[c] > 0 {
            centre.iter_mut().for_each(|x| *x = 0.0);
        }
    }
    for (p, &a) in paths.iter().zip(assign) {
        for (x, v) in centres[a].iter_mut().zip(p) {
            *x += v;
        }
    }
    for (c, centre) in centres.iter_mut().enumerate() {
        if counts[c] > 0 {
            let n = counts[c] as f64;
            centre.iter_mut().for_each(|x| *x /= n);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_clusters_give_their_centres_and_shares() -> Result<(), MpcError> {
        // 30 paths around (1, 2, 3) and 10 around (-2, -4, -6), perturbations of zero mean.
        let mut paths = Vec::new();
        for i in 0..30 {
            let e = [0.1, -0.1, 0.05, -0.05, 0.0][i % 5] * if i < 15 { 1.0 } else { -1.0 };
            paths.push(vec![1.0 + e, 2.0 - e, 3.0 + 2.0 * e]);
        }
        for i in 0..10 {
            let e = if i % 2 == 0 { 0.2 } else { -0.2 };
            paths.push(vec![-2.0 + e, -4.0, -6.0 - e]);
        }
        let out = cluster_paths(&paths, 2)?;
        assert_eq!(out.len(), 2);
        let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12);
        assert!(close(&out[0].path, &[-2.0, -4.0, -6.0]), "{:?}", out[0]);
        assert!(close(&out[1].path, &[1.0, 2.0, 3.0]), "{:?}", out[1]);
        assert!((out[0].weight - 0.25).abs() < 1e-12);
        assert!((out[1].weight - 0.75).abs() < 1e-12);
        // The same input gives the same result (no random start).
        assert_eq!(cluster_paths(&paths, 2)?, out);
        Ok(())
    }

    #[test]
    fn weights_sum_to_one() -> Result<(), MpcError> {
        // A skewed one-dimensional spread, as traffic errors are.
        let paths: Vec<Vec<f64>> = (0..200)
            .map(|i| {
                let x = (i as f64 * 0.37).sin();
                let v = if x < 0.0 { 3.0 * x * x * x } else { x };
                vec![v, 2.0 * v]
            })
            .collect();
        for k in 1..=5 {
            let out = cluster_paths(&paths, k)?;
            assert!(!out.is_empty() && out.len() <= k);
            let sum: f64 = out.iter().map(|p| p.weight).sum();
            assert!((sum - 1.0).abs() < 1e-12, "{k}: {sum}");
            assert!(out.windows(2).all(|w| w[0].path[0] <= w[1].path[0]));
        }
        Ok(())
    }

    #[test]
    fn bad_input_names_what_is_wrong() {
        let msg = |r: Result<Vec<WeightedPath>, MpcError>| r.map_err(|e| e.to_string()).err();
        assert_eq!(
            msg(cluster_paths(&[vec![1.0]], 2)).as_deref(),
            Some("setting `k` = 2: 1..=1 clusters (the paths given)")
        );
        assert_eq!(
            msg(cluster_paths(&[vec![1.0], vec![1.0, 2.0]], 1)).as_deref(),
            Some("paths[1]: 2 values, expected 1 as paths[0]")
        );
        assert_eq!(
            msg(cluster_paths(&[vec![f64::NAN]], 1)).as_deref(),
            Some("paths[0][0]: NaN is not finite")
        );
        assert!(msg(cluster_paths(&[], 1)).is_some());
    }
}
