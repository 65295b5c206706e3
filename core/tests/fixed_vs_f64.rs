//! Property tests of the fixed-point quaternion, vector and scalar primitives against an
//! f64 model written here in plain arithmetic (no crate).
//!
//! Every comparison is made against the f64 result *of the quantised inputs* (the exact
//! values the core saw, read back with `to_f64`), so the errors measured are those of
//! the fixed-point arithmetic alone, not of the input conversion.
//!
//! Error unit: one unit of 2⁻³⁰ (a Q30 LSB) unless stated otherwise; vectors in another
//! format (Rate Q25, Accel Q23) are measured in their own LSB. Quaternion and vector
//! errors are the largest component error.
//!
//! How the bounds were chosen: `measure_worst_case` (ignored; run it with
//! `MEASURE_CASES=1000000 cargo test -p gyrowarp-core --test fixed_vs_f64 -- --ignored
//! --nocapture`) draws cases from the same strategies with a fixed seed and prints the
//! worst error of each operation next to its bound. Each measured bound below is about
//! twice the worst case seen over 10⁶ cases (2× rounded up to the next half unit); the
//! worst case is written next to it. A bound marked "exact" is a proof, not a
//! measurement: the operation is one rounding of an exact integer result.

use core::f64::consts::PI;

use fixed::types::extra::{LeEqU32, U23, U25, U30};
use fixed::FixedI32;
use gyrowarp_core::camera::{Camera, CameraConfig};
use gyrowarp_core::math::q::inv_sqrt;
use gyrowarp_core::math::trig::atan2_q30;
use gyrowarp_core::math::{Accel, Quat, Rate, Vec3, Q30};
use gyrowarp_core::warp::Homography;
use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::TestRunner;

const ULP: f64 = 1.0 / (1u64 << 30) as f64;

// ---------------------------------------------------------------------------------
// Error bounds (units of 2⁻³⁰ unless stated; "worst" = worst of 10⁶ measured cases).
// ---------------------------------------------------------------------------------

/// Hamilton product (renormalised) vs the normalised f64 product of the quantised
/// inputs: ≤ 3·2⁻³⁰ per component (worst 1.37).
const B_PRODUCT: f64 = 3.0;
/// Rotation of a vector, in the vector format's LSB, vs the rotation represented by the
/// quantised q̂, R(q̂/|q̂|)·v̂. Dominated by |q̂| ≠ 1 (up to 2.4·2⁻³⁰, see B_NORM_GENERAL)
/// times |v| up to 95 % of the format's range: Q30 ≤ 24 LSB (worst 11.9), Rate (Q25,
/// |v| ≤ 60 rad/s) ≤ 23.5 LSB (worst 11.5), Accel (Q23, |v| ≤ 240 m/s²) ≤ 23.5 LSB
/// (worst 11.5).
const B_ROTATE_Q30: f64 = 24.0;
const B_ROTATE_RATE: f64 = 23.5;
const B_ROTATE_ACCEL: f64 = 23.5;
/// Rotation vs the same matrix formula R(q̂) applied to q̂ as it is (not renormalised):
/// the arithmetic alone, ≤ 3 LSB in every format (worst 1.33 Q30, 1.26 Rate and Accel).
const B_ROTATE_FORMULA: f64 = 3.0;
/// Rotation-matrix entries (to_mat3) and up_in_body vs R(q̂/|q̂|): ≤ 14·2⁻³⁰ (worst 6.91,
/// again the norm of q̂: the entries of R(q) scale with |q|²).
const B_MAT3: f64 = 14.0;
/// to_mat3 and up_in_body vs the formula R(q̂) on q̂ as it is: exact, ≤ ½·2⁻³⁰ (each entry
/// is one rounding of an exact i64 sum; worst 0.5).
const B_MAT3_FORMULA: f64 = 0.5;
/// exp(δ) vs [cos|δ̂|, sin|δ̂| δ̂/|δ̂|] per range of |δ|: 1e-9…1e-3 ≤ 1 (worst 0.5),
/// 1e-3…0.5 ≤ 2.5 (worst 1.05), 0.5…1.5 ≤ 19.5 (worst 9.62: the argument is halved
/// with truncation and the result squared back once or twice, each squaring doubling
/// the angle error), 1.5…3.4 (up to the Q30 range) ≤ 34.5 (worst 17.2).
const B_EXP_TINY: f64 = 1.0;
const B_EXP_MID: f64 = 2.5;
const B_EXP_LARGE: f64 = 19.5;
const B_EXP_HUGE: f64 = 34.5;
/// log(exp(δ)) vs δ̂ per range: 1e-9…1e-3 ≤ 1 (worst 0: exact in every case seen),
/// 1e-3…0.5 ≤ 8 (worst 4), 0.5…1.5 ≤ 20 (worst 10).
const B_LOGEXP_TINY: f64 = 1.0;
const B_LOGEXP_MID: f64 = 8.0;
const B_LOGEXP_LARGE: f64 = 20.0;
/// log(q) of a random unit quaternion vs atan2(|v|, w)·v/|v| (on w ≥ 0): ≤ 9.5 (worst
/// 4.60).
const B_LOG: f64 = 9.5;
/// slerp at a random f vs q̂0 ⊗ exp(f·log(±q̂0* ⊗ q̂1)) in f64: ≤ 20 (worst 9.91).
const B_SLERP: f64 = 20.0;
/// nlerp at a random f vs normalise((1−f) q̂0 + f (±q̂1)) in f64: ≤ 5.5 (worst 2.59).
const B_NLERP: f64 = 5.5;
/// Quat::normalize_raw of i64 quaternions of magnitude 2⁰…2⁶² vs the exact f64
/// normalisation: ≤ 6 (worst 2.86; block floating point keeps 30 bits of the input and
/// inv_sqrt's mantissa is Q30 in [0.5, 1], so ~2⁻²⁹ relative is the design's precision).
const B_NORMALIZE_QUAT: f64 = 6.0;
/// Vec3::normalize of i32 vectors of magnitude 2⁰…2³¹ (Q30, Rate, Accel: the result
/// does not depend on the format), same: ≤ 5 (worst 2.49).
const B_NORMALIZE_VEC: f64 = 5.0;
/// ||q| − 1| of results that end in the near-unit Newton step (mul, exp, slerp):
/// ≤ 2.5·2⁻³⁰ (worst 1.23).
const B_NORM_NEWTON: f64 = 2.5;
/// ||q| − 1| of results of the general normalisation (from_f64, normalize_raw, nlerp):
/// ≤ 6·2⁻³⁰ (worst 2.43 from_f64, 2.84 normalize_raw, 2.85 nlerp).
const B_NORM_GENERAL: f64 = 6.0;
/// Cross product of Q30 vectors: exact, ≤ ½·2⁻³⁰ (one rounding of an exact i64
/// difference; worst 0.5).
const B_CROSS: f64 = 0.5;
/// inv_sqrt relative error |got/want − 1| in units of 2⁻³⁰, x in 1…2⁶³, frac 0…62:
/// ≤ 7 (worst 3.47; the mantissa is Q30 in [0.5, 1], 29–30 significant bits).
const B_INV_SQRT: f64 = 7.0;
/// atan2_q30 absolute error in units of 2⁻³⁰ rad, all quadrants, |x|, |y| from 0 to
/// 2³¹ independently: ≤ 10 (worst 4.77).
const B_ATAN2: f64 = 10.0;

// ---------------------------------------------------------------------------------
// The f64 model.
// ---------------------------------------------------------------------------------

type Q4 = [f64; 4];
type V3 = [f64; 3];

fn qmul(a: Q4, b: Q4) -> Q4 {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

fn qconj(a: Q4) -> Q4 {
    [a[0], -a[1], -a[2], -a[3]]
}

fn qnorm(a: Q4) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2] + a[3] * a[3]).sqrt()
}

fn qunit(a: Q4) -> Q4 {
    let n = qnorm(a);
    a.map(|c| c / n)
}

fn vnorm(v: V3) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// R(q) of ALGORITHMS.md for a unit q.
fn mat(q: Q4) -> [[f64; 3]; 3] {
    let [w, x, y, z] = q;
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

fn mat_vec(m: [[f64; 3]; 3], v: V3) -> V3 {
    m.map(|r| r[0] * v[0] + r[1] * v[1] + r[2] * v[2])
}

fn qexp(d: V3) -> Q4 {
    let n = vnorm(d);
    if n == 0.0 {
        return [1.0, 0.0, 0.0, 0.0];
    }
    let s = n.sin() / n;
    [n.cos(), s * d[0], s * d[1], s * d[2]]
}

/// log on the hemisphere w ≥ 0: atan2(|v|, w) · v/|v|.
fn qlog(q: Q4) -> V3 {
    let q = if q[0] < 0.0 { q.map(|c| -c) } else { q };
    let v = [q[1], q[2], q[3]];
    let s = vnorm(v);
    if s == 0.0 {
        return [0.0; 3];
    }
    let r = s.atan2(q[0]) / s;
    v.map(|c| c * r)
}

fn slerp(q0: Q4, q1: Q4, f: f64) -> Q4 {
    let rel = qunit(qmul(qconj(q0), q1));
    let d = qlog(rel); // picks w ≥ 0: the shortest arc
    qunit(qmul(q0, qexp(d.map(|c| c * f))))
}

fn nlerp(q0: Q4, q1: Q4, f: f64, flip: bool) -> Q4 {
    let q1 = if flip { q1.map(|c| -c) } else { q1 };
    qunit(core::array::from_fn(|i| (1.0 - f) * q0[i] + f * q1[i]))
}

fn dot4(a: Q4, b: Q4) -> f64 {
    (0..4).map(|i| a[i] * b[i]).sum()
}

/// Largest component difference, in units of `unit`.
fn err<const N: usize>(got: [f64; N], want: [f64; N], unit: f64) -> f64 {
    (0..N)
        .map(|i| (got[i] - want[i]).abs() / unit)
        .fold(0.0, f64::max)
}

// ---------------------------------------------------------------------------------
// Strategies.
// ---------------------------------------------------------------------------------

/// Four standard normals from eight uniforms (Box–Muller).
fn normals4(u: [f64; 8]) -> Q4 {
    core::array::from_fn(|i| {
        let (u1, u2) = (u[2 * (i / 2)], u[2 * (i / 2) + 1]);
        let r = (-2.0 * u1.ln()).sqrt();
        if i % 2 == 0 {
            r * (2.0 * PI * u2).cos()
        } else {
            r * (2.0 * PI * u2).sin()
        }
    })
}

/// A random unit quaternion (uniform on S³): four normals, normalised in f64, then
/// converted with `Quat::from_f64`.
fn unit_quat() -> impl Strategy<Value = Quat> {
    prop::array::uniform8(1e-300f64..1.0).prop_filter_map("degenerate", |u| {
        let g = normals4(u);
        let n = qnorm(g);
        (n > 1e-6)
            .then(|| Quat::from_f64(g.map(|c| c / n)))
            .flatten()
    })
}

/// A random unit direction in 3-D.
fn direction() -> impl Strategy<Value = V3> {
    prop::array::uniform8(1e-300f64..1.0).prop_filter_map("degenerate", |u| {
        let g = normals4(u);
        let v = [g[0], g[1], g[2]];
        let n = vnorm(v);
        (n > 1e-6).then(|| v.map(|c| c / n))
    })
}

/// A half-angle vector with |δ| log-uniform in [lo, hi] rad, as Q30.
fn half_angle(lo: f64, hi: f64) -> impl Strategy<Value = Vec3<Q30>> {
    (direction(), 0.0f64..1.0).prop_map(move |(d, t)| {
        let m = (lo.ln() + t * (hi.ln() - lo.ln())).exp();
        Vec3::<Q30>::from_f64(d.map(|c| c * m))
    })
}

/// A vector of norm uniform in [0, max] in the given format.
fn vector<F: LeEqU32>(max: f64) -> impl Strategy<Value = Vec3<FixedI32<F>>> {
    (direction(), 0.0f64..1.0)
        .prop_map(move |(d, t)| Vec3::<FixedI32<F>>::from_f64(d.map(|c| c * t * max)))
}

/// An interpolation fraction in [0, 1] as Q30.
fn fraction() -> impl Strategy<Value = Q30> {
    (0i32..=(1 << 30)).prop_map(Q30::from_bits)
}

/// i64 quaternion components of magnitude ~2^k, k in 0…62 (tiny to huge).
fn raw_quat() -> impl Strategy<Value = [i64; 4]> {
    (prop::array::uniform8(1e-300f64..1.0), 0.0f64..62.0).prop_filter_map("zero", |(u, k)| {
        let g = normals4(u);
        let n = g.iter().fold(0.0f64, |a, c| a.max(c.abs()));
        let s = 2f64.powf(k) / n; // the largest component has magnitude 2^k
        let r = g.map(|c| (c * s).round().clamp(i64::MIN as f64, i64::MAX as f64) as i64);
        r.iter().any(|&c| c != 0).then_some(r)
    })
}

/// i32 vector components of magnitude ~2^k, k in 0…31.
fn raw_vec() -> impl Strategy<Value = [i32; 3]> {
    (direction(), 0.0f64..31.0).prop_filter_map("zero", |(d, k)| {
        let n = d.iter().fold(0.0f64, |a, c| a.max(c.abs()));
        let s = 2f64.powf(k) / n;
        let r = d.map(|c| (c * s).round().clamp(i32::MIN as f64, i32::MAX as f64) as i32);
        r.iter().any(|&c| c != 0).then_some(r)
    })
}

/// Positive i64 with log-uniform magnitude in [1, 2⁶³), and a fraction-bit count 0…62.
fn inv_sqrt_input() -> impl Strategy<Value = (i64, u32)> {
    (0.0f64..63.0, 0u32..=62).prop_map(|(k, frac)| {
        let x = 2f64.powf(k).round().clamp(1.0, i64::MAX as f64) as i64;
        (x.max(1), frac)
    })
}

/// (y, x) raw i32 with independent random signs and magnitudes ~2^k, k in 0…31.
fn atan2_input() -> impl Strategy<Value = (i32, i32)> {
    let comp = (any::<bool>(), 0.0f64..31.0, any::<bool>()).prop_map(|(zero, k, neg)| {
        if zero && k < 1.0 {
            return 0; // about 1 in 62 of each component is exactly 0 (the axes)
        }
        let m = 2f64.powf(k).round().min(i32::MAX as f64) as i64;
        (if neg { -m - 1 } else { m }) as i32 // -m-1 reaches i32::MIN
    });
    (comp.clone(), comp).prop_filter("origin", |&(y, x)| x != 0 || y != 0)
}

// ---------------------------------------------------------------------------------
// The error of each operation for one input (shared by the properties and the
// measurement).
// ---------------------------------------------------------------------------------

fn e_product(a: Quat, b: Quat) -> f64 {
    let want = qunit(qmul(a.to_f64(), b.to_f64()));
    err(a.mul(b).to_f64(), want, ULP)
}

fn e_rotate<F: LeEqU32>(q: Quat, v: Vec3<FixedI32<F>>) -> f64 {
    let lsb = 1.0 / (1u64 << FixedI32::<F>::FRAC_NBITS) as f64;
    let want = mat_vec(mat(qunit(q.to_f64())), v.to_f64());
    err(q.rotate(v).to_f64(), want, lsb)
}

/// Rotation vs the matrix formula applied to q̂ as it is (not renormalised): the error of
/// the arithmetic alone, without the effect of |q̂| ≠ 1.
fn e_rotate_formula<F: LeEqU32>(q: Quat, v: Vec3<FixedI32<F>>) -> f64 {
    let lsb = 1.0 / (1u64 << FixedI32::<F>::FRAC_NBITS) as f64;
    let want = mat_vec(mat(q.to_f64()), v.to_f64());
    err(q.rotate(v).to_f64(), want, lsb)
}

fn e_mat3_formula(q: Quat) -> f64 {
    let want = mat(q.to_f64());
    let got = q.to_mat3().to_f64();
    (0..3)
        .map(|i| err(got[i], want[i], ULP))
        .fold(0.0, f64::max)
}

/// ||q| − 1| in units of 2⁻³⁰.
fn e_norm(q: Quat) -> f64 {
    (qnorm(q.to_f64()) - 1.0).abs() / ULP
}

fn e_mat3(q: Quat) -> f64 {
    let want = mat(qunit(q.to_f64()));
    let got = q.to_mat3().to_f64();
    (0..3)
        .map(|i| err(got[i], want[i], ULP))
        .fold(0.0, f64::max)
}

fn e_up_formula(q: Quat) -> f64 {
    err(q.up_in_body().to_f64(), mat(q.to_f64())[2], ULP)
}

fn e_up(q: Quat) -> f64 {
    let want = mat(qunit(q.to_f64()))[2];
    err(q.up_in_body().to_f64(), want, ULP)
}

fn e_exp(d: Vec3<Q30>) -> f64 {
    err(Quat::exp(d).to_f64(), qexp(d.to_f64()), ULP)
}

fn e_log_exp(d: Vec3<Q30>) -> f64 {
    err(Quat::exp(d).log().to_f64(), d.to_f64(), ULP)
}

fn e_log(q: Quat) -> f64 {
    err(q.log().to_f64(), qlog(q.to_f64()), ULP)
}

fn e_slerp(a: Quat, b: Quat, f: Q30) -> f64 {
    let want = slerp(a.to_f64(), b.to_f64(), f.to_num::<f64>());
    err(a.slerp(b, f).to_f64(), want, ULP)
}

fn e_nlerp(a: Quat, b: Quat, f: Q30) -> f64 {
    let (qa, qb, ff) = (a.to_f64(), b.to_f64(), f.to_num::<f64>());
    let got = a.nlerp(b, f).to_f64();
    let d = dot4(qa, qb);
    let e = |flip| err(got, nlerp(qa, qb, ff, flip), ULP);
    if d.abs() < 1e-6 {
        // The hemisphere test itself is ambiguous this close to 90°: either is right.
        e(false).min(e(true))
    } else {
        e(d < 0.0)
    }
}

fn e_normalize_quat(r: [i64; 4]) -> f64 {
    let got = Quat::normalize_raw(r).expect("non-zero").to_f64();
    err(got, qunit(r.map(|c| c as f64)), ULP)
}

fn e_normalize_vec<F: LeEqU32>(r: [i32; 3]) -> f64 {
    let got = Vec3::<FixedI32<F>>::from_bits(r)
        .normalize()
        .expect("non-zero")
        .to_f64();
    let v = r.map(|c| c as f64);
    let n = vnorm(v);
    err(got, v.map(|c| c / n), ULP)
}

fn e_cross(a: Vec3<Q30>, b: Vec3<Q30>) -> f64 {
    err(a.cross(b).to_f64(), cross(a.to_f64(), b.to_f64()), ULP)
}

fn e_inv_sqrt((x, frac): (i64, u32)) -> f64 {
    let (m, e) = inv_sqrt(x, frac).expect("positive");
    let got = m as f64 * ULP * 2f64.powi(e);
    let want = 1.0 / (x as f64 / 2f64.powi(frac as i32)).sqrt();
    (got / want - 1.0).abs() / ULP
}

fn e_atan2((y, x): (i32, i32)) -> f64 {
    let got = atan2_q30(y, x) as f64 * ULP;
    let want = (y as f64).atan2(x as f64);
    (got - want).abs() / ULP
}

// ---------------------------------------------------------------------------------
// The properties.
// ---------------------------------------------------------------------------------

fn check(name: &str, e: f64, bound: f64) -> Result<(), TestCaseError> {
    prop_assert!(e <= bound, "{name}: error {e:.3} units > bound {bound}");
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn product(a in unit_quat(), b in unit_quat()) {
        check("product", e_product(a, b), B_PRODUCT)?;
        check("|product| - 1", e_norm(a.mul(b)), B_NORM_NEWTON)?;
    }

    #[test]
    fn conjugate_is_exact(q in unit_quat()) {
        // Conjugation only negates: exact; and q ⊗ q* is the identity within the
        // product's bound.
        let c = q.conj().to_f64();
        let f = q.to_f64();
        prop_assert_eq!(c, [f[0], -f[1], -f[2], -f[3]]);
        check("q⊗q*", err(q.mul(q.conj()).to_f64(), [1.0, 0.0, 0.0, 0.0], ULP), B_PRODUCT)?;
        check("|from_f64| - 1", e_norm(q), B_NORM_GENERAL)?;
    }

    #[test]
    fn rotate_q30(q in unit_quat(), v in vector::<U30>(1.9)) {
        check("rotate Q30", e_rotate(q, v), B_ROTATE_Q30)?;
        check("rotate Q30 (formula)", e_rotate_formula(q, v), B_ROTATE_FORMULA)?;
    }

    #[test]
    fn rotate_rate(q in unit_quat(), v in vector::<U25>(60.0)) {
        check("rotate Rate", e_rotate(q, v), B_ROTATE_RATE)?;
        check("rotate Rate (formula)", e_rotate_formula(q, v), B_ROTATE_FORMULA)?;
    }

    #[test]
    fn rotate_accel(q in unit_quat(), v in vector::<U23>(240.0)) {
        check("rotate Accel", e_rotate(q, v), B_ROTATE_ACCEL)?;
        check("rotate Accel (formula)", e_rotate_formula(q, v), B_ROTATE_FORMULA)?;
    }

    #[test]
    fn to_mat3_and_up_in_body(q in unit_quat()) {
        check("to_mat3", e_mat3(q), B_MAT3)?;
        check("up_in_body", e_up(q), B_MAT3)?;
        check("to_mat3 (formula)", e_mat3_formula(q), B_MAT3_FORMULA)?;
        check("up_in_body (formula)", e_up_formula(q), B_MAT3_FORMULA)?;
    }

    #[test]
    fn exp_tiny(d in half_angle(1e-9, 1e-3)) {
        check("exp tiny", e_exp(d), B_EXP_TINY)?;
        check("log∘exp tiny", e_log_exp(d), B_LOGEXP_TINY)?;
        check("|exp| - 1", e_norm(Quat::exp(d)), B_NORM_NEWTON)?;
    }

    #[test]
    fn exp_mid(d in half_angle(1e-3, 0.5)) {
        check("exp mid", e_exp(d), B_EXP_MID)?;
        check("log∘exp mid", e_log_exp(d), B_LOGEXP_MID)?;
        check("|exp| - 1", e_norm(Quat::exp(d)), B_NORM_NEWTON)?;
    }

    #[test]
    fn exp_large(d in half_angle(0.5, 1.5)) {
        check("exp large", e_exp(d), B_EXP_LARGE)?;
        check("log∘exp large", e_log_exp(d), B_LOGEXP_LARGE)?;
        check("|exp| - 1", e_norm(Quat::exp(d)), B_NORM_NEWTON)?;
    }

    #[test]
    fn exp_huge(d in half_angle(1.5, 3.4)) {
        // Beyond π/2 log returns the other hemisphere, so only exp is checked.
        check("exp huge", e_exp(d), B_EXP_HUGE)?;
    }

    #[test]
    fn log(q in unit_quat()) {
        check("log", e_log(q), B_LOG)?;
    }

    #[test]
    fn slerp_and_nlerp(a in unit_quat(), b in unit_quat(), f in fraction()) {
        check("slerp", e_slerp(a, b, f), B_SLERP)?;
        check("nlerp", e_nlerp(a, b, f), B_NLERP)?;
        check("|slerp| - 1", e_norm(a.slerp(b, f)), B_NORM_NEWTON)?;
        check("|nlerp| - 1", e_norm(a.nlerp(b, f)), B_NORM_GENERAL)?;
    }

    #[test]
    fn slerp_and_nlerp_endpoints(a in unit_quat(), b in unit_quat()) {
        // f = 0 gives q0 and f = 1 gives ±q1, within the same bounds.
        let (z, o) = (Q30::ZERO, Q30::from_bits(1 << 30));
        check("slerp(0)", e_slerp(a, b, z), B_SLERP)?;
        check("slerp(1)", e_slerp(a, b, o), B_SLERP)?;
        check("nlerp(0)", e_nlerp(a, b, z), B_NLERP)?;
        check("nlerp(1)", e_nlerp(a, b, o), B_NLERP)?;
    }

    #[test]
    fn normalize_raw_quaternion(r in raw_quat()) {
        check("normalize_raw", e_normalize_quat(r), B_NORMALIZE_QUAT)?;
        check("|normalize_raw| - 1", e_norm(Quat::normalize_raw(r).unwrap()), B_NORM_GENERAL)?;
    }

    #[test]
    fn normalize_vectors(r in raw_vec()) {
        check("normalize Q30", e_normalize_vec::<U30>(r), B_NORMALIZE_VEC)?;
        check("normalize Rate", e_normalize_vec::<U25>(r), B_NORMALIZE_VEC)?;
        check("normalize Accel", e_normalize_vec::<U23>(r), B_NORMALIZE_VEC)?;
    }

    #[test]
    fn cross_product(a in vector::<U30>(1.0), b in vector::<U30>(1.0)) {
        check("cross", e_cross(a, b), B_CROSS)?;
    }

    #[test]
    fn inv_sqrt_over_decades(i in inv_sqrt_input()) {
        check("inv_sqrt", e_inv_sqrt(i), B_INV_SQRT)?;
    }

    #[test]
    fn atan2_all_quadrants(i in atan2_input()) {
        check("atan2", e_atan2(i), B_ATAN2)?;
    }
}

#[test]
fn zero_inputs() {
    assert!(Quat::normalize_raw([0; 4]).is_none());
    assert!(Vec3::<Rate>::ZERO.normalize().is_none());
    assert!(Vec3::<Accel>::ZERO.normalize().is_none());
    assert_eq!(inv_sqrt(0, 30), None);
    assert_eq!(atan2_q30(0, 0), 0);
    assert_eq!(Quat::exp(Vec3::<Q30>::ZERO), Quat::IDENTITY);
    assert_eq!(Quat::IDENTITY.log(), Vec3::<Q30>::ZERO);
}

// ---------------------------------------------------------------------------------
// Measurement (ignored): the worst error of each operation over many cases.
// ---------------------------------------------------------------------------------

fn worst<S: Strategy>(s: S, n: usize, f: impl Fn(S::Value) -> f64) -> f64 {
    let mut runner = TestRunner::deterministic();
    let mut w: f64 = 0.0;
    for _ in 0..n {
        let v = s.new_tree(&mut runner).expect("strategy").current();
        w = w.max(f(v));
    }
    w
}

#[test]
#[ignore = "measurement, not a test: prints the worst errors that the bounds are set from"]
fn measure_worst_case() {
    let n: usize = std::env::var("MEASURE_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(200_000);
    let qq = || (unit_quat(), unit_quat());
    let qqf = || (unit_quat(), unit_quat(), fraction());
    let rows: Vec<(&str, f64, f64)> = vec![
        (
            "product",
            worst(qq(), n, |(a, b)| e_product(a, b)),
            B_PRODUCT,
        ),
        (
            "rotate Q30",
            worst((unit_quat(), vector::<U30>(1.9)), n, |(q, v)| {
                e_rotate(q, v)
            }),
            B_ROTATE_Q30,
        ),
        (
            "rotate Rate (Q25 LSB)",
            worst((unit_quat(), vector::<U25>(60.0)), n, |(q, v)| {
                e_rotate(q, v)
            }),
            B_ROTATE_RATE,
        ),
        (
            "rotate Accel (Q23 LSB)",
            worst((unit_quat(), vector::<U23>(240.0)), n, |(q, v)| {
                e_rotate(q, v)
            }),
            B_ROTATE_ACCEL,
        ),
        (
            "rotate Q30 (formula)",
            worst((unit_quat(), vector::<U30>(1.9)), n, |(q, v)| {
                e_rotate_formula(q, v)
            }),
            B_ROTATE_FORMULA,
        ),
        (
            "rotate Rate (formula)",
            worst((unit_quat(), vector::<U25>(60.0)), n, |(q, v)| {
                e_rotate_formula(q, v)
            }),
            B_ROTATE_FORMULA,
        ),
        (
            "rotate Accel (formula)",
            worst((unit_quat(), vector::<U23>(240.0)), n, |(q, v)| {
                e_rotate_formula(q, v)
            }),
            B_ROTATE_FORMULA,
        ),
        ("to_mat3", worst(unit_quat(), n, e_mat3), B_MAT3),
        ("up_in_body", worst(unit_quat(), n, e_up), B_MAT3),
        (
            "to_mat3 (formula)",
            worst(unit_quat(), n, e_mat3_formula),
            B_MAT3_FORMULA,
        ),
        (
            "up_in_body (formula)",
            worst(unit_quat(), n, e_up_formula),
            B_MAT3_FORMULA,
        ),
        (
            "exp 1e-9..1e-3",
            worst(half_angle(1e-9, 1e-3), n, e_exp),
            B_EXP_TINY,
        ),
        (
            "exp 1e-3..0.5",
            worst(half_angle(1e-3, 0.5), n, e_exp),
            B_EXP_MID,
        ),
        (
            "exp 0.5..1.5",
            worst(half_angle(0.5, 1.5), n, e_exp),
            B_EXP_LARGE,
        ),
        (
            "exp 1.5..3.4",
            worst(half_angle(1.5, 3.4), n, e_exp),
            B_EXP_HUGE,
        ),
        (
            "log∘exp 1e-9..1e-3",
            worst(half_angle(1e-9, 1e-3), n, e_log_exp),
            B_LOGEXP_TINY,
        ),
        (
            "log∘exp 1e-3..0.5",
            worst(half_angle(1e-3, 0.5), n, e_log_exp),
            B_LOGEXP_MID,
        ),
        (
            "log∘exp 0.5..1.5",
            worst(half_angle(0.5, 1.5), n, e_log_exp),
            B_LOGEXP_LARGE,
        ),
        ("log", worst(unit_quat(), n, e_log), B_LOG),
        (
            "slerp",
            worst(qqf(), n, |(a, b, f)| e_slerp(a, b, f)),
            B_SLERP,
        ),
        (
            "nlerp",
            worst(qqf(), n, |(a, b, f)| e_nlerp(a, b, f)),
            B_NLERP,
        ),
        (
            "normalize_raw (quat)",
            worst(raw_quat(), n, e_normalize_quat),
            B_NORMALIZE_QUAT,
        ),
        (
            "Vec3::normalize",
            worst(raw_vec(), n, e_normalize_vec::<U25>),
            B_NORMALIZE_VEC,
        ),
        (
            "|mul| - 1",
            worst(qq(), n, |(a, b)| e_norm(a.mul(b))),
            B_NORM_NEWTON,
        ),
        (
            "|exp| - 1 (1e-3..0.5)",
            worst(half_angle(1e-3, 0.5), n, |d| e_norm(Quat::exp(d))),
            B_NORM_NEWTON,
        ),
        (
            "|exp| - 1 (0.5..1.5)",
            worst(half_angle(0.5, 1.5), n, |d| e_norm(Quat::exp(d))),
            B_NORM_NEWTON,
        ),
        (
            "|slerp| - 1",
            worst(qqf(), n, |(a, b, f)| e_norm(a.slerp(b, f))),
            B_NORM_NEWTON,
        ),
        (
            "|from_f64| - 1",
            worst(unit_quat(), n, e_norm),
            B_NORM_GENERAL,
        ),
        (
            "|nlerp| - 1",
            worst(qqf(), n, |(a, b, f)| e_norm(a.nlerp(b, f))),
            B_NORM_GENERAL,
        ),
        (
            "|normalize_raw| - 1",
            worst(raw_quat(), n, |r| e_norm(Quat::normalize_raw(r).unwrap())),
            B_NORM_GENERAL,
        ),
        (
            "cross",
            worst((vector::<U30>(1.0), vector::<U30>(1.0)), n, |(a, b)| {
                e_cross(a, b)
            }),
            B_CROSS,
        ),
        (
            "inv_sqrt (relative)",
            worst(inv_sqrt_input(), n, e_inv_sqrt),
            B_INV_SQRT,
        ),
        ("atan2", worst(atan2_input(), n, e_atan2), B_ATAN2),
    ];
    println!("{n} cases each; errors in units of 2^-30 (rotate: the vector format's LSB)");
    println!(
        "{:<24} {:>10} {:>10} {:>8}",
        "operation", "worst", "bound", "bound/worst"
    );
    for (name, w, b) in rows {
        println!("{name:<24} {w:>10.3} {b:>10} {:>8.2}", b / w);
    }
}

/// K · R · K⁻¹ in f64 for a pinhole camera and the quaternion `q`.
fn krk(c: &CameraConfig, q: Q4) -> [[f64; 3]; 3] {
    let k = [[c.fx, 0.0, c.cx], [0.0, c.fy, c.cy], [0.0, 0.0, 1.0]];
    let k_inv = [
        [1.0 / c.fx, 0.0, -c.cx / c.fx],
        [0.0, 1.0 / c.fy, -c.cy / c.fy],
        [0.0, 0.0, 1.0],
    ];
    let mul = |a: [[f64; 3]; 3], b: [[f64; 3]; 3]| -> [[f64; 3]; 3] {
        core::array::from_fn(|i| core::array::from_fn(|j| (0..3).map(|m| a[i][m] * b[m][j]).sum()))
    };
    mul(mul(k, mat(q)), k_inv)
}

/// The strips' homographies against K·R·K⁻¹ of the quantised quaternion, for a camera
/// whose intrinsic ratios fit i32 (1280 × 720 at f = 1000 px: the i32 × i32 products)
/// and one whose do not (1920 × 1080 at f = 400 px, c_x/f_x = 2.4: the i64 products).
#[test]
fn strip_homographies_are_k_r_k_inverse() {
    for (w, h, f) in [(1280u32, 720u32, 1000.0), (1920, 1080, 400.0)] {
        let c = CameraConfig::pinhole(
            w,
            h,
            f,
            f * 1.01,
            (w as f64 - 1.0) / 2.0,
            (h as f64 - 1.0) / 2.0,
        );
        let cam = Camera::new(&c).unwrap();
        for k in 0..50 {
            let a = 0.02 * k as f64;
            let q = Quat::exp(Vec3::<Q30>::from_f64([0.3 * a, -0.2 * a, 0.5 * a]));
            let got = Homography::from_rotation(&cam, q).to_f64();
            let want = krk(&c, q.to_f64());
            // The rotation matrix's rounding (~10⁻⁹) times the intrinsics: 10⁻⁷ for the
            // dimensionless entries, 10⁻⁴ px for the translations, 10⁻¹¹ /px for the
            // perspective row.
            for i in 0..3 {
                for j in 0..3 {
                    let tol = match (i, j) {
                        (2, 0) | (2, 1) => 1e-11,
                        (0, 2) | (1, 2) => 1e-4,
                        _ => 1e-7,
                    };
                    let e = (got[i][j] - want[i][j]).abs();
                    assert!(
                        e < tol,
                        "{w}×{h} f {f}, k {k}: h{i}{j} {} vs {}",
                        got[i][j],
                        want[i][j]
                    );
                }
            }
        }
    }
}
