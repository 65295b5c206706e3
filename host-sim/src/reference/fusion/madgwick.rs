//! Madgwick's gradient-descent filter (Madgwick 2010), ALGORITHMS.md § Madgwick, with and
//! without a magnetometer.
//!
//! The objective is ½|f|² with f = R(q)ᵀ ẑ − â (and, with a magnetometer, f_m =
//! R(q)ᵀ d − m̂); one normalised gradient step of length beta·dt is taken per sample in
//! quaternion space, after the gyro step (which uses the exact exponential map instead of
//! the paper's first-order Euler step):
//!
//! ```text
//! ∇   = J_aᵀ f_a (+ J_mᵀ f_m),   evaluated at q_{k−1}
//! q_k = normalise(q_{k−1} ⊗ exp(ω̄ dt / 2) − beta · dt · ∇/|∇|)     (no step when ∇ = 0)
//! ```
//!
//! Magnetometer reference: h = R(q_{k−1}) m̂ is the field direction in the world,
//! d = [0, √(h_x² + h_y²), h_z] the same field turned to magnetic north (+y in ENU), so the
//! magnetometer only corrects heading and inclination errors, never the tilt.
//! Each term is used only when its reading is present and of non-zero length.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use super::initial::initial_orientation;
use super::interval::{IntegrationParams, SampleClock, Step};
use super::rest::RestDetector;
use super::{predicted_up, rotation_matrix, unit_or_none, ReferenceFilter, UpdateOutcome};

/// Madgwick gain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MadgwickParams {
    /// Length of the gradient step per second, in quaternion units per second
    /// (≈ half the correction rate in rad/s), default 3/64 = 0.046875.
    pub beta: f64,
}

impl Default for MadgwickParams {
    fn default() -> Self {
        MadgwickParams { beta: 0.046875 }
    }
}

/// Jᵀ f for the gravity objective at q (ALGORITHMS.md):
/// ∇w = −2y f1 + 2x f2, ∇x = 2z f1 + 2w f2 − 4x f3, ∇y = −2w f1 + 2z f2 − 4y f3,
/// ∇z = 2x f1 + 2y f2, with f = R(q)ᵀ ẑ − â.
pub fn gravity_gradient(q: &Quaternion<f64>, accel_unit: Vector3<f64>) -> Quaternion<f64> {
    let (w, x, y, z) = (q.w, q.i, q.j, q.k);
    let f = predicted_up(q) - accel_unit;
    Quaternion::new(
        -2.0 * y * f.x + 2.0 * x * f.y,
        2.0 * z * f.x + 2.0 * w * f.y - 4.0 * x * f.z,
        -2.0 * w * f.x + 2.0 * z * f.y - 4.0 * y * f.z,
        2.0 * x * f.x + 2.0 * y * f.y,
    )
}

/// J_mᵀ f_m for the magnetometer objective at q, with m̂ the unit field in camera axes:
/// h = R(q) m̂, d = [0, √(h_x² + h_y²), h_z], f_m = R(q)ᵀ d − m̂ and the Jacobian of
/// ALGORITHMS.md (d held constant, d_x = 0).
pub fn magnetic_gradient(q: &Quaternion<f64>, mag_unit: Vector3<f64>) -> Quaternion<f64> {
    let (w, x, y, z) = (q.w, q.i, q.j, q.k);
    let r = rotation_matrix(q);
    let h = r * mag_unit;
    let dy = (h.x * h.x + h.y * h.y).sqrt();
    let dz = h.z;
    // g = R(q)ᵀ d, written out as in the contract.
    let g1 = 2.0 * (x * y + w * z) * dy + 2.0 * (x * z - w * y) * dz;
    let g2 = (1.0 - 2.0 * (x * x + z * z)) * dy + 2.0 * (y * z + w * x) * dz;
    let g3 = 2.0 * (y * z - w * x) * dy + (1.0 - 2.0 * (x * x + y * y)) * dz;
    let f1 = g1 - mag_unit.x;
    let f2 = g2 - mag_unit.y;
    let f3 = g3 - mag_unit.z;
    // Rows ∂g_i/∂[w, x, y, z].
    let dg1 = [
        2.0 * z * dy - 2.0 * y * dz,
        2.0 * y * dy + 2.0 * z * dz,
        2.0 * x * dy - 2.0 * w * dz,
        2.0 * w * dy + 2.0 * x * dz,
    ];
    let dg2 = [
        2.0 * x * dz,
        -4.0 * x * dy + 2.0 * w * dz,
        2.0 * z * dz,
        -4.0 * z * dy + 2.0 * y * dz,
    ];
    let dg3 = [
        -2.0 * x * dy,
        -2.0 * w * dy - 4.0 * x * dz,
        2.0 * z * dy - 4.0 * y * dz,
        2.0 * y * dy,
    ];
    let c = |i: usize| dg1[i] * f1 + dg2[i] * f2 + dg3[i] * f3;
    Quaternion::new(c(0), c(1), c(2), c(3))
}

/// Filter `madgwick`.
#[derive(Debug, Clone, PartialEq)]
pub struct MadgwickFilter {
    clock: SampleClock,
    params: MadgwickParams,
    q: UnitQuaternion<f64>,
}

impl MadgwickFilter {
    /// A filter that has seen no sample.
    pub fn new(integration: IntegrationParams, params: MadgwickParams) -> Self {
        MadgwickFilter {
            clock: SampleClock::new(integration),
            params,
            q: UnitQuaternion::identity(),
        }
    }

    /// The rest detector, when rest detection is on.
    pub fn rest_detector(&self) -> Option<&RestDetector> {
        self.clock.rest()
    }
}

impl Default for MadgwickFilter {
    fn default() -> Self {
        Self::new(IntegrationParams::default(), MadgwickParams::default())
    }
}

impl ReferenceFilter for MadgwickFilter {
    fn update(
        &mut self,
        t: f64,
        gyro_c: Vector3<f64>,
        accel_c: Option<Vector3<f64>>,
        mag_c: Option<Vector3<f64>>,
    ) -> UpdateOutcome {
        match self.clock.step(t, gyro_c, accel_c) {
            Step::First => {
                self.q = initial_orientation(accel_c);
                UpdateOutcome::Initialised
            }
            Step::Rejected => UpdateOutcome::Rejected,
            Step::Gap => UpdateOutcome::Gap,
            Step::Interval { dt, omega_bar } => {
                let q_prev = self.q.into_inner();
                let mut grad = Quaternion::new(0.0, 0.0, 0.0, 0.0);
                if let Some(a) = unit_or_none(accel_c) {
                    grad += gravity_gradient(&q_prev, a);
                }
                if let Some(m) = unit_or_none(mag_c) {
                    grad += magnetic_gradient(&q_prev, m);
                }
                let delta = UnitQuaternion::from_scaled_axis(omega_bar * dt).into_inner();
                let mut q = q_prev * delta;
                let n = grad.norm();
                if n > 0.0 {
                    q -= grad * (self.params.beta * dt / n);
                }
                self.q = UnitQuaternion::from_quaternion(q);
                UpdateOutcome::Integrated
            }
        }
    }

    fn orientation(&self) -> UnitQuaternion<f64> {
        self.q
    }

    fn bias(&self) -> Vector3<f64> {
        self.clock.bias()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::fusion::test_support::tilt_error;

    const DT: f64 = 0.001;

    /// Central-difference gradient of ½|f|² in the 4 quaternion coordinates.
    fn numeric_gradient(
        q: Quaternion<f64>,
        objective: impl Fn(&Quaternion<f64>) -> f64,
    ) -> Quaternion<f64> {
        let h = 1e-6;
        let mut g = [0.0; 4];
        for (i, gi) in g.iter_mut().enumerate() {
            let mut p = q.coords;
            let mut m = q.coords;
            p[i] += h;
            m[i] -= h;
            *gi = (objective(&Quaternion::from(p)) - objective(&Quaternion::from(m))) / (2.0 * h);
        }
        // coords are [i, j, k, w].
        Quaternion::new(g[3], g[0], g[1], g[2])
    }

    #[test]
    fn gravity_gradient_is_the_gradient_of_the_objective() {
        let q = UnitQuaternion::from_euler_angles(0.4, -0.3, 1.2).into_inner();
        let a = Vector3::new(0.2, 0.5, 0.8).normalize();
        let analytic = gravity_gradient(&q, a);
        let numeric = numeric_gradient(q, |q| 0.5 * (predicted_up(q) - a).norm_squared());
        assert!(
            (analytic - numeric).norm() < 1e-8,
            "{analytic:?} vs {numeric:?}"
        );
    }

    #[test]
    fn magnetic_gradient_is_the_gradient_for_fixed_reference() {
        let q = UnitQuaternion::from_euler_angles(-0.2, 0.35, 2.0).into_inner();
        let m = Vector3::new(0.3, -0.6, 0.5).normalize();
        let h = rotation_matrix(&q) * m;
        let d = Vector3::new(0.0, (h.x * h.x + h.y * h.y).sqrt(), h.z);
        let analytic = magnetic_gradient(&q, m);
        let numeric = numeric_gradient(q, |p| {
            0.5 * (rotation_matrix(p).transpose() * d - m).norm_squared()
        });
        assert!(
            (analytic - numeric).norm() < 1e-8,
            "{analytic:?} vs {numeric:?}"
        );
    }

    #[test]
    fn converges_from_a_wrong_tilt() {
        let up = Vector3::new(40f64.to_radians().sin(), 0.0, 40f64.to_radians().cos());
        let g = up * 9.81;
        let mut f = MadgwickFilter::new(
            IntegrationParams::with_rest_bias(false),
            MadgwickParams::default(),
        );
        // First sample claims level.
        f.update(
            0.0,
            Vector3::zeros(),
            Some(Vector3::new(0.0, 0.0, 9.81)),
            None,
        );
        let mut errs = vec![tilt_error(&f.orientation(), up)];
        for k in 1..=20_000 {
            f.update(k as f64 * DT, Vector3::zeros(), Some(g), None);
            if k % 1000 == 0 {
                errs.push(tilt_error(&f.orientation(), up));
            }
        }
        // The step is beta·dt in quaternion units, i.e. ≈ 2·beta = 0.1 rad/s of rotation:
        // 40° (0.70 rad) takes ≈ 7 s, then the estimate dithers within ~2·beta·dt.
        assert!(errs[5] > 5f64.to_radians(), "{errs:?}");
        // Far from the optimum the tilt falls at a steady ≈ 2·beta rad/s (a little less:
        // part of ∇ is radial in quaternion space and is undone by the normalisation).
        let rate = (errs[1] - errs[6]) / 5.0;
        assert!((0.085..=0.105).contains(&rate), "{rate}");
        assert!(errs[8] < 0.05f64.to_radians(), "{errs:?}");
        assert!(errs[20] < 0.01f64.to_radians(), "{errs:?}");
    }

    #[test]
    fn magnetometer_recovers_heading() {
        // True orientation: heading 70° (about world z), then tilted 20° about camera x.
        let q_true = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 70f64.to_radians())
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 20f64.to_radians());
        // Field: north (+y) and down, inclination 60°.
        let inc = 60f64.to_radians();
        let field_w = Vector3::new(0.0, inc.cos(), -inc.sin()) * 48.0; // µT
        let g_c = q_true.inverse() * Vector3::new(0.0, 0.0, 9.81);
        let m_c = q_true.inverse() * field_w;
        let mut f = MadgwickFilter::default();
        f.update(0.0, Vector3::zeros(), Some(g_c), Some(m_c));
        // Initial alignment: tilt right, heading not.
        assert!(tilt_error(&f.orientation(), g_c.normalize()) < 1e-12);
        let err0 = f.orientation().angle_to(&q_true);
        assert!(err0 > 1.0, "{err0}");
        let mut err_at = Vec::new();
        for k in 1..=40_000 {
            f.update(k as f64 * DT, Vector3::zeros(), Some(g_c), Some(m_c));
            if k % 5000 == 0 {
                err_at.push(f.orientation().angle_to(&q_true));
            }
        }
        // Heading error falls by ≈ 0.1 rad/s: 70° in ≈ 15 s.
        assert!(err_at[1] > 0.1, "{err_at:?}"); // still turning at 10 s

        // Converged, the fixed-length step dithers about the optimum by ≲ 2·beta·dt
        // (1e-4 rad at 1 kHz); measured ≈ 0.002–0.004°.
        assert!(err_at[7] < 0.01f64.to_radians(), "{err_at:?}");
        assert!(tilt_error(&f.orientation(), g_c.normalize()) < 0.05f64.to_radians());
    }

    #[test]
    fn without_corrections_it_is_the_gyro_filter() {
        let mut m = MadgwickFilter::default();
        let mut g = super::super::GyroFilter::default();
        for k in 0..=1000 {
            let t = k as f64 * DT;
            let w = Vector3::new((3.0 * t).sin(), 0.2, -0.4 * t);
            m.update(t, w, None, None);
            g.update(t, w, None, None);
        }
        assert_eq!(m.orientation(), g.orientation());
    }
}
