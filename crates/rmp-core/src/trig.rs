//! Sines and cosines of many angles in one pass.
//!
//! Forward kinematics needs `(sin q_i, cos q_i)` of every revolute joint, one
//! scalar libm call each; on a humanoid that call is a large share of the
//! kinematic pass. [`sin_cos`] computes them for a whole slice with
//! branch-free arithmetic on four lanes at a time, which the compiler maps to
//! the vector units, with libm's accuracy:
//!
//! - **Range reduction** (Cody and Waite, as in fdlibm): `x = k pi/2 + r`,
//!   `|r| <= pi/4`, with `pi/2` split into three 33-bit parts and a tail, so
//!   that `k p1` is exact and `x - k p1` is exact (Sterbenz), and the reduced
//!   argument is carried as a double-double `r = hi + lo`; valid for
//!   `|x| <= `[`REDUCTION_LIMIT`] (`|k| < 2^16`).
//! - **Kernels**: fdlibm's minimax polynomials for `sin` and `cos` on
//!   `[-pi/4, pi/4]` (degree 13 and 14), with the first-order correction of
//!   the tail `lo`.
//! - **Quadrant**: `k mod 4` swaps and negates the two results.
//!
//! Angles beyond the limit, and non-finite ones, go to libm (`f64::sin_cos`).
//! The results agree with libm to within one unit in the last place (the
//! tests check it on a million angles up to `|x| = 1e4` and near the
//! multiples of `pi/2`).

/// Largest `|x|` reduced here; beyond it [`sin_cos`] calls libm.
pub const REDUCTION_LIMIT: f64 = 1.0e5;

/// `pi/2 = PIO2_1 + PIO2_2 + PIO2_3 + PIO2_3T`: the first three parts hold 33
/// significant bits each, so `k PIO2_n` is exact for `|k| < 2^20`.
const PIO2_1: f64 = 1.5707963267341256;
const PIO2_2: f64 = 6.077100506303966e-11;
const PIO2_3: f64 = 2.0222662487111665e-21;
const PIO2_3T: f64 = 8.4784276603689e-32;

/// `1.5 * 2^52`: `y + ROUND_MAGIC` rounds `y` to the nearest integer (ties to
/// even) for `|y| < 2^51`, and its low mantissa bits are that integer modulo
/// a power of two.
const ROUND_MAGIC: f64 = 6_755_399_441_055_744.0;

/// fdlibm's `__kernel_sin` coefficients: `sin r = r + S1 r^3 + ... + S6 r^13`.
const S1: f64 = -0.16666666666666632;
const S2: f64 = 0.00833333333332249;
const S3: f64 = -0.0001984126982985795;
const S4: f64 = 2.7557313707070068e-06;
const S5: f64 = -2.5050760253406863e-08;
const S6: f64 = 1.58969099521155e-10;

/// fdlibm's `__kernel_cos` coefficients: `cos r = 1 - r^2/2 + C1 r^4 + ... + C6 r^14`.
const C1: f64 = 0.0416666666666666;
const C2: f64 = -0.001388888888887411;
const C3: f64 = 2.480158728947673e-05;
const C4: f64 = -2.7557314351390663e-07;
const C5: f64 = 2.087572321298175e-09;
const C6: f64 = -1.1359647557788195e-11;

/// The lanes processed together.
const LANES: usize = 4;

/// `(s, e)` with `s = fl(a + b)` and `a + b = s + e` exactly (Knuth's two-sum).
#[inline(always)]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let b_virtual = s - a;
    (s, (a - (s - b_virtual)) + (b - b_virtual))
}

/// `(sin x, cos x)` for `|x| <= REDUCTION_LIMIT`, branch-free.
#[inline(always)]
fn sin_cos_reduced(x: f64) -> (f64, f64) {
    let shifted = x * std::f64::consts::FRAC_2_PI + ROUND_MAGIC;
    let quadrant = shifted.to_bits() & 3;
    let k = shifted - ROUND_MAGIC;
    // x - k p1 is exact; the other parts are subtracted in double-double.
    let (hi, lo) = two_sum(x - k * PIO2_1, -k * PIO2_2);
    let (hi, lo_3) = two_sum(hi, -k * PIO2_3);
    let lo = lo + lo_3 - k * PIO2_3T;
    let (hi, lo) = (hi + lo, lo - ((hi + lo) - hi));

    let z = hi * hi;
    let v = z * hi;
    let sin_poly = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
    let sin_r = hi - ((z * (0.5 * lo - v * sin_poly) - lo) - v * S1);
    let cos_poly = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
    let half_z = 0.5 * z;
    let w = 1.0 - half_z;
    let cos_r = w + (((1.0 - w) - half_z) + (z * cos_poly - hi * lo));

    // Quadrant q: sin = (s, c, -s, -c)[q], cos = (c, -s, -c, s)[q].
    let swap = 0u64.wrapping_sub(quadrant & 1);
    let (s_bits, c_bits) = (sin_r.to_bits(), cos_r.to_bits());
    let sin_bits = (c_bits & swap) | (s_bits & !swap);
    let cos_bits = (s_bits & swap) | (c_bits & !swap);
    let sign = 1u64 << 63;
    let sin_sign = (quadrant & 2) << 62;
    let cos_sign = ((quadrant + 1) & 2) << 62;
    debug_assert!(sin_sign | cos_sign <= sign);
    (f64::from_bits(sin_bits ^ sin_sign), f64::from_bits(cos_bits ^ cos_sign))
}

/// `sin[i], cos[i] = sin angles[i], cos angles[i]` for every `i`, to within
/// one ulp of libm (see the module docs). The three slices must have the
/// same length; only the common prefix is written otherwise.
///
/// The CPU's vector extensions are detected once, at the first call: the
/// same arithmetic (no fused multiply-adds, so the same bits) runs on AVX2 or
/// AVX-512 lanes where the machine has them, on SSE2 (x86-64's baseline) or
/// NEON otherwise.
pub fn sin_cos(angles: &[f64], sin: &mut [f64], cos: &mut [f64]) {
    sin_cos_dispatched(angles, sin, cos);
}

#[multiversion::multiversion(targets("x86_64+avx512f+avx512dq", "x86_64+avx2+fma", "aarch64+neon"))]
fn sin_cos_dispatched(angles: &[f64], sin: &mut [f64], cos: &mut [f64]) {
    sin_cos_lanes(angles, sin, cos);
}

#[inline(always)]
fn sin_cos_lanes(angles: &[f64], sin: &mut [f64], cos: &mut [f64]) {
    debug_assert!(angles.len() == sin.len() && angles.len() == cos.len());
    let n = angles.len().min(sin.len()).min(cos.len());
    let (angles, sin, cos) = (&angles[..n], &mut sin[..n], &mut cos[..n]);
    let mut chunks = angles
        .chunks_exact(LANES)
        .zip(sin.chunks_exact_mut(LANES).zip(cos.chunks_exact_mut(LANES)));
    for (x, (s, c)) in &mut chunks {
        let x: &[f64; LANES] = x.try_into().unwrap_or(&[0.0; LANES]);
        let (sin_x, cos_x) = sin_cos_array(x);
        s.copy_from_slice(&sin_x);
        c.copy_from_slice(&cos_x);
    }
    let done = n - n % LANES;
    for i in done..n {
        (sin[i], cos[i]) = sin_cos_one(angles[i]);
    }
}

/// `(sin x[i], cos x[i])` of a few angles side by side (lanes), each equal to
/// [`sin_cos_one`]`(x[i])` to the bit: branch-free when every angle is within
/// [`REDUCTION_LIMIT`], one angle at a time otherwise. Inlined into its
/// caller, so that a caller compiled for AVX2 or AVX-512 (the batch kernels
/// of [`crate::batch`]) runs it on those lanes.
#[inline(always)]
pub(crate) fn sin_cos_array<const N: usize>(x: &[f64; N]) -> ([f64; N], [f64; N]) {
    let (mut s, mut c) = ([0.0; N], [0.0; N]);
    if x.iter().all(|v| v.abs() <= REDUCTION_LIMIT) {
        for lane in 0..N {
            (s[lane], c[lane]) = sin_cos_reduced(x[lane]);
        }
    } else {
        for lane in 0..N {
            (s[lane], c[lane]) = sin_cos_one(x[lane]);
        }
    }
    (s, c)
}

/// `(sin x, cos x)` of one angle, by the same kernel (libm beyond its range).
#[inline]
pub fn sin_cos_one(x: f64) -> (f64, f64) {
    if x.abs() <= REDUCTION_LIMIT {
        sin_cos_reduced(x)
    } else {
        x.sin_cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The baseline build of [`sin_cos`]'s loop (no run-time dispatch).
    fn sin_cos_portable(angles: &[f64], sin: &mut [f64], cos: &mut [f64]) {
        sin_cos_lanes(angles, sin, cos);
    }

    /// Distance in ulps between `a` and the reference `b`: the number of
    /// doubles between them (both finite, any signs).
    fn ulps(a: f64, b: f64) -> u64 {
        let key = |x: f64| {
            let bits = x.to_bits() as i64;
            if bits < 0 {
                i64::MIN - bits
            } else {
                bits
            }
        };
        key(a).abs_diff(key(b))
    }

    /// Largest ulp distance from libm over `angles`, through the batch path.
    fn worst_against_libm(angles: &[f64]) -> (u64, f64) {
        let mut s = vec![0.0; angles.len()];
        let mut c = vec![0.0; angles.len()];
        sin_cos(angles, &mut s, &mut c);
        let mut worst = (0, 0.0);
        for (i, &x) in angles.iter().enumerate() {
            let d = ulps(s[i], x.sin()).max(ulps(c[i], x.cos()));
            if d > worst.0 {
                worst = (d, x);
            }
        }
        worst
    }

    /// A small deterministic generator (SplitMix64) of uniform numbers in [0, 1).
    fn uniforms(seed: u64, n: usize) -> Vec<f64> {
        let mut state = seed;
        (0..n)
            .map(|_| {
                state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
                let mut z = state;
                z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
                z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
                ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
            })
            .collect()
    }

    #[test]
    fn within_one_ulp_of_libm_up_to_1e4() {
        let angles: Vec<f64> = uniforms(1, 1_000_000).iter().map(|u| (2.0 * u - 1.0) * 1.0e4).collect();
        let (worst, at) = worst_against_libm(&angles);
        assert!(worst <= 1, "{worst} ulps at {at}");
    }

    #[test]
    fn within_one_ulp_of_libm_over_the_joint_range() {
        let angles: Vec<f64> = uniforms(2, 1_000_000)
            .iter()
            .map(|u| (2.0 * u - 1.0) * 2.0 * std::f64::consts::PI)
            .collect();
        let (worst, at) = worst_against_libm(&angles);
        assert!(worst <= 1, "{worst} ulps at {at}");
    }

    #[test]
    fn within_one_ulp_of_libm_for_tiny_and_subnormal_angles() {
        let angles: Vec<f64> = uniforms(3, 100_000)
            .iter()
            .enumerate()
            .map(|(i, u)| if i % 2 == 0 { 1.0 } else { -1.0 } * 10f64.powf(-320.0 + 320.0 * u))
            .chain([0.0, -0.0, f64::MIN_POSITIVE, 5e-324])
            .collect();
        let (worst, at) = worst_against_libm(&angles);
        assert!(worst <= 1, "{worst} ulps at {at}");
    }

    /// Near `k pi/2` the reduced argument cancels to a few ulps of `pi/2`'s
    /// rounding: the double-double reduction must keep the small result's
    /// relative accuracy.
    #[test]
    fn within_one_ulp_of_libm_near_the_multiples_of_half_pi() {
        let mut angles = Vec::new();
        for k in -6400i64..=6400 {
            let x = k as f64 * std::f64::consts::FRAC_PI_2;
            let mut y = x;
            let mut z = x;
            for _ in 0..8 {
                angles.extend([y, z]);
                y = y.next_up();
                z = z.next_down();
            }
        }
        let (worst, at) = worst_against_libm(&angles);
        assert!(worst <= 1, "{worst} ulps at {at}");
    }

    /// The dispatched build (AVX2/AVX-512 where this CPU has them) and the
    /// baseline one give the same bits.
    #[test]
    fn the_dispatched_and_the_portable_builds_agree_bit_for_bit() {
        let angles: Vec<f64> = uniforms(5, 100_003).iter().map(|u| (2.0 * u - 1.0) * 2.0e5).collect();
        let (mut s1, mut c1) = (vec![0.0; angles.len()], vec![0.0; angles.len()]);
        let (mut s2, mut c2) = (s1.clone(), c1.clone());
        sin_cos(&angles, &mut s1, &mut c1);
        sin_cos_portable(&angles, &mut s2, &mut c2);
        for i in 0..angles.len() {
            assert_eq!(s1[i].to_bits(), s2[i].to_bits(), "sin {}", angles[i]);
            assert_eq!(c1[i].to_bits(), c2[i].to_bits(), "cos {}", angles[i]);
        }
    }

    #[test]
    fn beyond_the_reduction_limit_and_non_finite_angles_are_libms() {
        let angles = [
            2.0e5,
            -3.5e7,
            1e300,
            f64::MAX,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            0.5,
        ];
        let mut s = [0.0; 8];
        let mut c = [0.0; 8];
        sin_cos(&angles, &mut s, &mut c);
        for i in 0..angles.len() {
            let (ls, lc) = angles[i].sin_cos();
            assert!(
                s[i].to_bits() == ls.to_bits() || (i == 7 && ulps(s[i], ls) <= 1),
                "sin {}",
                angles[i]
            );
            assert!(
                c[i].to_bits() == lc.to_bits() || (i == 7 && ulps(c[i], lc) <= 1),
                "cos {}",
                angles[i]
            );
        }
    }

    #[test]
    fn the_remainder_lanes_and_the_single_angle_path_agree_with_the_batch() {
        let angles: Vec<f64> = uniforms(4, 11).iter().map(|u| (2.0 * u - 1.0) * 10.0).collect();
        let mut s = vec![0.0; 11];
        let mut c = vec![0.0; 11];
        sin_cos(&angles, &mut s, &mut c);
        for i in 0..angles.len() {
            assert_eq!((s[i].to_bits(), c[i].to_bits()), {
                let (a, b) = sin_cos_one(angles[i]);
                (a.to_bits(), b.to_bits())
            });
        }
    }
}
