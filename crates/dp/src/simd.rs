//! The block evaluation's AVX2 kernel: two uniform state axes, the interleaved value/level
//! table, four controls per register (our level set's hot loop, `solver.rs` `pair_block`).
//!
//! Every lane does the operations of [`UniformAxes::interp_pair_inside`]'s fast path
//! (`grid.rs`) in the same order, with the same IEEE operations (no FMA is enabled, and none is
//! written), so the results are the same bits as the baseline build's. A group of four controls
//! of which any is not strictly inside a cell (outside the grid, NaN, within the snap tolerance
//! of a node, a corner window out of the table) or, with `renormalise`, touches an infinite
//! corner, is left to the caller, which takes its controls one by one as before.
//!
//! [`UniformAxes::interp_pair_inside`]: crate::grid::UniformAxes

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::{
    __m256d, _CMP_GE_OQ, _CMP_GT_OQ, _CMP_LE_OQ, _CMP_LT_OQ, _mm_cvtsd_f64, _mm_setr_pd,
    _mm_unpackhi_pd, _mm256_add_epi64, _mm256_add_pd, _mm256_and_pd, _mm256_castpd_si256,
    _mm256_castpd256_pd128, _mm256_castsi256_pd, _mm256_cmp_pd, _mm256_extract_epi64,
    _mm256_extractf128_pd, _mm256_movemask_pd, _mm256_mul_epu32, _mm256_mul_pd, _mm256_or_pd,
    _mm256_permute4x64_pd, _mm256_set_m128d, _mm256_set1_epi64x, _mm256_set1_pd, _mm256_setr_pd,
    _mm256_sub_epi64, _mm256_sub_pd, _mm256_unpackhi_pd, _mm256_unpacklo_pd,
};

use crate::grid::TOL;

/// Lanes per group: one AVX2 register of `f64`.
pub(crate) const LANES: usize = 4;

/// Two uniform axes as [`UniformAxes<2>`](crate::grid::UniformAxes) holds them.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Uniform2 {
    pub(crate) lo: [f64; 2],
    pub(crate) inv_h: [f64; 2],
    pub(crate) last_tol: [f64; 2],
    /// Axis 1's stride (axis 0's is 1).
    pub(crate) s1: usize,
}

/// Whether this CPU runs [`pairs_block`] (AVX2; `std` caches the test).
#[inline]
pub(crate) fn available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// The totals `cost + value` and levels of the controls of a block (next states `xs`, two
/// coordinates each, stage costs `costs`) into `ql` and `ok`, as `pair_block` writes them, for
/// every full group of [`LANES`] controls strictly inside, among the first 64 groups; bit `g` of
/// the result is set for each group `g` left to the caller (who also takes the controls past
/// the full groups).
///
/// Call only where [`available`] is `true` (the `target_feature` contract).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(crate) fn pairs_block(
    u: &Uniform2,
    pairs: &[[f64; 2]],
    renormalise: bool,
    xs: &[f64],
    costs: &[f64],
    ql: &mut [[f64; 2]],
    ok: &mut [bool],
) -> u64 {
    /// `1.5 · 2^52`, as in `interp_pair_inside`.
    const ROUND: f64 = 6_755_399_441_055_744.0;
    let round = _mm256_set1_pd(ROUND);
    let one = _mm256_set1_pd(1.0);
    let half = _mm256_set1_pd(0.5);
    let neg_tol = _mm256_set1_pd(-TOL);
    let mid_tol = _mm256_set1_pd(0.5 - TOL);
    let abs_mask = _mm256_castsi256_pd(_mm256_set1_epi64x(i64::MAX));
    let (lo0, lo1) = (_mm256_set1_pd(u.lo[0]), _mm256_set1_pd(u.lo[1]));
    let (ih0, ih1) = (_mm256_set1_pd(u.inv_h[0]), _mm256_set1_pd(u.inv_h[1]));
    let (hi0, hi1) = (_mm256_set1_pd(u.last_tol[0]), _mm256_set1_pd(u.last_tol[1]));
    let round_bits = _mm256_set1_epi64x(ROUND.to_bits() as i64);
    let s1v = _mm256_set1_epi64x(u.s1 as i64);
    let inf = _mm256_set1_pd(f64::INFINITY);
    let neg_inf = _mm256_set1_pd(f64::NEG_INFINITY);
    // The window of `s1 + 2` nodes (at least 2: `saturating_add`).
    let span = u.s1.saturating_add(2);
    let mut left = 0u64;
    let groups = xs
        .chunks_exact(2 * LANES)
        .zip(costs.chunks_exact(LANES))
        .zip(ql.chunks_exact_mut(LANES))
        .zip(ok.chunks_exact_mut(LANES));
    for (g, (((x, c), qg), kg)) in groups.enumerate() {
        if g == 64 {
            break;
        }
        // Axis 0 and axis 1 of the four states (struct of arrays).
        let x0 = _mm256_setr_pd(x[0], x[2], x[4], x[6]);
        let x1 = _mm256_setr_pd(x[1], x[3], x[5], x[7]);
        let t0 = _mm256_mul_pd(_mm256_sub_pd(x0, lo0), ih0);
        let t1 = _mm256_mul_pd(_mm256_sub_pd(x1, lo1), ih1);
        let y0 = _mm256_add_pd(t0, round);
        let y1 = _mm256_add_pd(t1, round);
        let r0 = _mm256_sub_pd(y0, round);
        let r1 = _mm256_sub_pd(y1, round);
        let down0 = _mm256_cmp_pd::<_CMP_GT_OQ>(r0, t0);
        let down1 = _mm256_cmp_pd::<_CMP_GT_OQ>(r1, t1);
        // f = t - (r - (down ? 1 : 0)).
        let f0 = _mm256_sub_pd(t0, _mm256_sub_pd(r0, _mm256_and_pd(down0, one)));
        let f1 = _mm256_sub_pd(t1, _mm256_sub_pd(r1, _mm256_and_pd(down1, one)));
        let inside = |t: __m256d, hi: __m256d, f: __m256d| {
            let dev = _mm256_and_pd(_mm256_sub_pd(f, half), abs_mask);
            _mm256_and_pd(
                _mm256_and_pd(
                    _mm256_cmp_pd::<_CMP_GE_OQ>(t, neg_tol),
                    _mm256_cmp_pd::<_CMP_LE_OQ>(t, hi),
                ),
                _mm256_cmp_pd::<_CMP_LT_OQ>(dev, mid_tol),
            )
        };
        let mid = _mm256_and_pd(inside(t0, hi0, f0), inside(t1, hi1, f1));
        if _mm256_movemask_pd(mid) != 0b1111 {
            left |= 1 << g;
            continue;
        }
        // i = (bits(y) - bits(ROUND)) - down (down is all ones: -1), base = i0 + i1 s1 (i1 and
        // s1 are below 2^32 inside a grid: the 32-bit multiply is exact).
        let i0 = _mm256_add_epi64(
            _mm256_sub_epi64(_mm256_castpd_si256(y0), round_bits),
            _mm256_castpd_si256(down0),
        );
        let i1 = _mm256_add_epi64(
            _mm256_sub_epi64(_mm256_castpd_si256(y1), round_bits),
            _mm256_castpd_si256(down1),
        );
        let base = _mm256_add_epi64(i0, _mm256_mul_epu32(i1, s1v));
        let b = [
            _mm256_extract_epi64::<0>(base) as usize,
            _mm256_extract_epi64::<1>(base) as usize,
            _mm256_extract_epi64::<2>(base) as usize,
            _mm256_extract_epi64::<3>(base) as usize,
        ];
        // One checked window per state, as in `interp_pair_inside`: its first two nodes and
        // its last two.
        let win = |k: usize| {
            let w = pairs.get(b[k]..b[k].wrapping_add(span))?;
            Some((w.first_chunk::<2>()?, w.last_chunk::<2>()?))
        };
        let (Some((p0, q0)), Some((p1, q1)), Some((p2, q2)), Some((p3, q3))) =
            (win(0), win(1), win(2), win(3))
        else {
            left |= 1 << g;
            continue;
        };
        // A corner of the four states: values and levels (lanes 0, 1, 2, 3 each).
        let corner = |a: &[f64; 2], b: &[f64; 2], c: &[f64; 2], d: &[f64; 2]| {
            let ac = _mm256_set_m128d(_mm_setr_pd(c[0], c[1]), _mm_setr_pd(a[0], a[1]));
            let bd = _mm256_set_m128d(_mm_setr_pd(d[0], d[1]), _mm_setr_pd(b[0], b[1]));
            (_mm256_unpacklo_pd(ac, bd), _mm256_unpackhi_pd(ac, bd))
        };
        let (a0v, a0l) = corner(&p0[0], &p1[0], &p2[0], &p3[0]);
        let (z0v, z0l) = corner(&p0[1], &p1[1], &p2[1], &p3[1]);
        let (a1v, a1l) = corner(&q0[0], &q1[0], &q2[0], &q3[0]);
        let (z1v, z1l) = corner(&q0[1], &q1[1], &q2[1], &q3[1]);
        // lerp(f, a, z) = (1 - f) a + f z, as `lerp_pair`.
        let lerp = |f: __m256d, a: __m256d, z: __m256d| {
            let gf = _mm256_sub_pd(one, f);
            _mm256_add_pd(_mm256_mul_pd(gf, a), _mm256_mul_pd(f, z))
        };
        let v = lerp(f1, lerp(f0, a0v, z0v), lerp(f0, a1v, z1v));
        let l = lerp(f1, lerp(f0, a0l, z0l), lerp(f0, a1l, z1l));
        if renormalise {
            let hit = _mm256_or_pd(
                _mm256_cmp_pd::<_CMP_GE_OQ>(v, inf),
                _mm256_cmp_pd::<_CMP_GE_OQ>(l, inf),
            );
            if _mm256_movemask_pd(hit) != 0 {
                left |= 1 << g;
                continue;
            }
        }
        let total = _mm256_add_pd(_mm256_setr_pd(c[0], c[1], c[2], c[3]), v);
        let fine = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(total, neg_inf));
        let (t, lv) = (lanes(total), lanes(l));
        for ((q, &t), &l) in qg.iter_mut().zip(&t).zip(&lv) {
            *q = [t, l];
        }
        if fine == 0b1111 {
            kg.fill(true);
        } else {
            for (k, o) in kg.iter_mut().enumerate() {
                *o = fine & (1 << k) != 0;
            }
        }
    }
    left
}

/// The four lanes of `v`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn lanes(v: __m256d) -> [f64; LANES] {
    let lo = _mm256_castpd256_pd128(v);
    let hi = _mm256_extractf128_pd::<1>(v);
    // Lane 3 through a permute, so that no lane needs a store.
    let l3 = _mm256_castpd256_pd128(_mm256_permute4x64_pd::<0b11>(v));
    [
        _mm_cvtsd_f64(lo),
        _mm_cvtsd_f64(_mm_unpackhi_pd(lo, lo)),
        _mm_cvtsd_f64(hi),
        _mm_cvtsd_f64(l3),
    ]
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;
    use crate::Axis;
    use crate::grid::{SmallLocator, UniformAxes, build_stage};

    /// The kernel's totals and levels are `interp_pair_inside`'s, bit for bit, wherever it
    /// takes a group; the groups it leaves hold a state that the scalar path does not take
    /// strictly inside (or an infinite corner with `renormalise`).
    #[test]
    fn kernel_equals_the_scalar_fast_path_bit_for_bit() {
        if !available() {
            return;
        }
        let axes = [
            Axis::uniform("a", 0.0, 1.0, 6).unwrap(),
            Axis::uniform("b", -1.0, 2.0, 5).unwrap(),
        ];
        let strides = [1, 6];
        let mut coords = vec![0.0; 11];
        let mut locs = vec![Default::default(); 2];
        build_stage(
            &axes,
            &strides,
            &[0.0, -1.0],
            &[1.0, 2.0],
            &mut coords,
            &mut locs,
        );
        let two = UniformAxes::<2>::of(&locs).unwrap();
        let u = two.uniform2().unwrap();
        let mut pairs: Vec<[f64; 2]> = (0..30)
            .map(|i| [(i as f64 * 0.731).sin(), (i as f64 * 0.377).cos() - 0.5])
            .collect();
        pairs[17][0] = f64::INFINITY;
        // States inside cells, on nodes, within the snap tolerance, outside, NaN.
        let mut xs = Vec::new();
        let mut seed = 0x9e37_79b9_u64;
        for i in 0..400 {
            seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
            let r = (seed >> 11) as f64 / (1u64 << 53) as f64;
            // Groups of four: of every four groups, the first holds a state on a node, the
            // second one within the snap tolerance of a node, the fourth one outside and one
            // NaN, so that the kernel must leave each for its own reason.
            let (a, b) = match i % 16 {
                0 => (0.2, 0.5),
                4 => (0.2 + 1e-12, 0.6),
                12 => (-0.01, r),
                13 => (f64::NAN, r),
                _ => (r * 1.0, -1.0 + 3.0 * ((r * 7.3).fract())),
            };
            xs.extend([a, b]);
        }
        let costs: Vec<f64> = (0..400)
            .map(|i| {
                if i % 37 == 5 {
                    f64::INFINITY
                } else {
                    0.01 * i as f64
                }
            })
            .collect();
        for renormalise in [false, true] {
            let (mut taken, mut left_groups) = (0, 0);
            for block in 0..(400 / 32) {
                let (x, c) = (
                    &xs[block * 64..block * 64 + 64],
                    &costs[block * 32..block * 32 + 32],
                );
                let mut ql = vec![[0.0; 2]; 32];
                let mut ok = vec![false; 32];
                // SAFETY: AVX2 was tested above.
                #[allow(unsafe_code)]
                let left = unsafe { pairs_block(&u, &pairs, renormalise, x, c, &mut ql, &mut ok) };
                for g in 0..8 {
                    let scalar: Vec<_> = (g * 4..g * 4 + 4)
                        .map(|i| {
                            two.interp_pair_inside(&locs, &coords, &pairs, &x[2 * i..2 * i + 2])
                        })
                        .collect();
                    if left & (1 << g) != 0 {
                        left_groups += 1;
                        continue;
                    }
                    taken += 1;
                    for (k, s) in scalar.iter().enumerate() {
                        let i = g * 4 + k;
                        let [v, l] = s.expect("a taken group is inside");
                        assert!(!(renormalise && (v == f64::INFINITY || l == f64::INFINITY)));
                        let total = c[i] + v;
                        assert_eq!(ql[i][0].to_bits(), total.to_bits(), "control {i}");
                        assert_eq!(ql[i][1].to_bits(), l.to_bits(), "control {i}");
                        assert_eq!(ok[i], total > f64::NEG_INFINITY);
                    }
                }
            }
            assert!(
                taken > 10 && left_groups > 10,
                "{taken} taken, {left_groups} left"
            );
        }
    }
}
