//! A second-order Butterworth low-pass in fixed point, in the difference form that keeps
//! its precision at very low cut-off frequencies.
//!
//! The bilinear Butterworth biquad H(z) = b₀(1 + z⁻¹)²/(1 + a₁z⁻¹ + a₂z⁻²) has, for
//! τ = 3 s at 286 Hz, a₁ = −1.99967 and a₂ = 0.99967: the direct forms subtract nearly
//! equal products and amplify rounding by 1/(1 − pole)² ≈ 10⁷. Written with the first
//! difference `v[n] = y[n] − y[n−1]` the same filter reads
//!
//! ```text
//! v[n] = v[n−1] + b₀ (x[n] + 2x[n−1] + x[n−2] − 4 y[n−2]) − α v[n−1]
//! y[n] = y[n−1] + v[n]                      (α = a₁ + 2, and a₂ = 1 − α + 4b₀)
//! ```
//!
//! where both coefficients are small and kept to 31 significant bits, the DC gain is exactly one
//! whatever their rounding (a constant input makes the bracket vanish), and a constant
//! input is a fixed point with no rounding at all — so no error-feedback remainder is
//! needed. Inputs are raw i32 values of any Q format; the output and the states carry
//! [`GUARD`] = 20 more fraction bits.

use super::coeffs::Coef;

/// Guard bits of the output and the states.
pub const GUARD: u32 = 20;

/// One channel's state (24 bytes: the two past inputs are kept raw).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Butterworth {
    x1: i32,
    x2: i32,
    y1: i64,
    v1: i64,
}

impl Butterworth {
    /// The steady state for a constant raw input `x` (output x, zero slope).
    pub const fn steady(x: i32) -> Self {
        Self {
            x1: x,
            x2: x,
            y1: (x as i64) << GUARD,
            v1: 0,
        }
    }

    /// The last output (the input's format plus [`GUARD`] bits).
    pub const fn output(&self) -> i64 {
        self.y1
    }

    /// Takes the raw input `x`, returns the output with [`GUARD`] more fraction bits
    /// (0 < b₀ < 1, 0 < α < 4).
    #[inline(always)]
    pub fn step(&mut self, x: i32, b0: Coef, alpha: Coef) -> i64 {
        self.step_by(x, |a| b0.scale(a), |a| alpha.scale(a))
    }

    /// [`Butterworth::step`] with the two coefficient products given as functions
    /// (`Coef::scale` or, on a 64-bit host, the same value by [`step_all`]'s wide form).
    #[inline(always)]
    fn step_by(&mut self, x: i32, b0: impl Fn(i64) -> i64, alpha: impl Fn(i64) -> i64) -> i64 {
        // Bounds, which make every operation below exact (no saturation needed): the
        // guarded inputs are below 2^51; the filter is stable with a peak gain of 1.043
        // (the overshoot of its step response), so |y| < 2^51.1 and |v| < 2^52; the
        // bracket is then below 2^55, and each product term below 2^53. The clamps of v
        // (±2^53) and y (±2^54) keep the bounds true even for a corrupted state.
        let g = |v: i32| (v as i64) << GUARD;
        let y2 = self.y1 - self.v1;
        let bracket = g(x) + 2 * g(self.x1) + g(self.x2) - 4 * y2;
        let d = b0(bracket) - alpha(self.v1);
        // Whatever the state within the clamps: |y2| ≤ 2^54 + 2^53, |bracket| < 2^57 and,
        // with b₀ < 1 and α < 4 (the bilinear design of any cut-off below Nyquist,
        // `coeffs::butterworth`: b₀ → 1 and α → 4 as it nears it), |d| < 2^57 + 2^55, so
        // v (< 2^58) and y (< 2^59) below are plain sums. The clamps are tested together
        // (a left-open range test of each, one branch) and applied only outside: the
        // same values as clamping both at every step.
        let v = self.v1 + d;
        let y = self.y1 + v;
        let in_v = (v + (1 << 53)) as u64; // < 2^54 ⟺ −2^53 ≤ v < 2^53
        let in_y = ((y + (1 << 54)) as u64) >> 1; // < 2^54 ⟺ −2^54 ≤ y < 2^54
        if (in_v | in_y) < 1 << 54 {
            self.v1 = v;
            self.y1 = y;
        } else {
            self.v1 = v.clamp(-(1 << 53), 1 << 53);
            self.y1 = (self.y1 + self.v1).clamp(-(1 << 54), 1 << 54);
        }
        self.x2 = self.x1;
        self.x1 = x;
        self.y1
    }
}

/// [`Butterworth::step`] of each channel of `f` with its input `x[i]`, all with the same
/// coefficients: on a 64-bit host their form is tested once for all of them.
#[inline(always)]
pub fn step_all<const N: usize>(
    f: &mut [Butterworth; N],
    x: [i32; N],
    b0: Coef,
    alpha: Coef,
) -> [i64; N] {
    #[cfg(target_pointer_width = "64")]
    if let (Some(b), Some(a)) = (b0.wide(), alpha.wide()) {
        let mut y = [0i64; N];
        for i in 0..N {
            y[i] = f[i].step_by(x[i], |v| b.scale(v), |v| a.scale(v));
        }
        return y;
    }
    // On a 32-bit Cortex-M3/M4 the outputs by `from_fn`: a zeroed array first is a
    // `memclr` call there for six channels (measured, `firmware/bench.sh`: 6,393 →
    // 6,117 instructions per VQF update). Not on Armv6-M, where the `from_fn` closure is
    // not inlined (18,199 → 18,723), nor on a 64-bit host (+40).
    #[cfg(all(not(armv6m), not(target_pointer_width = "64")))]
    {
        core::array::from_fn(|i| f[i].step(x[i], b0, alpha))
    }
    #[cfg(any(armv6m, target_pointer_width = "64"))]
    {
        let mut y = [0i64; N];
        for i in 0..N {
            y[i] = f[i].step(x[i], b0, alpha);
        }
        y
    }
}

/// round(x / 2^s) of an i128 to i64, saturating.
#[inline(always)]
pub(crate) fn round_i128(x: i128, s: u32) -> i64 {
    let r = (x.saturating_add(1i128 << (s - 1))) >> s;
    if r > i64::MAX as i128 {
        i64::MAX
    } else if r < i64::MIN as i128 {
        i64::MIN
    } else {
        r as i64
    }
}

#[cfg(test)]
mod tests {
    use super::super::coeffs::butterworth;
    use super::*;

    #[test]
    fn the_fallback_above_nyquist_is_the_three_tap_average() {
        // ω₀ dt/2 ≥ 1.5 (τ far below the period): b₀ = 1/4, α = 2, y = (x + 2x₁ + x₂)/4.
        let (b0, alpha) = butterworth(1e-6, 0.01);
        let mut f = Butterworth::steady(0);
        let xs = [1000, -3000, 7, 123_456, -99, 0, 42, 42, 42];
        let (mut x1, mut x2) = (0i64, 0i64);
        for &x in &xs {
            let y = f.step(x, b0, alpha);
            let want = ((x as i64 + 2 * x1 + x2) << GUARD) / 4;
            assert_eq!(y, want, "x = {x}");
            (x2, x1) = (x1, x as i64);
        }
    }

    #[test]
    fn matches_the_direct_form_in_f64_and_has_unit_dc_gain() {
        let dt = 0.0035;
        let (b0q, aq) = butterworth(3.0, dt);
        let b0 = b0q.to_f64();
        let alpha = aq.to_f64();
        let (a1, a2) = (alpha - 2.0, 1.0 - alpha + 4.0 * b0);
        let mut f = Butterworth::steady(0);
        let (mut x1, mut x2, mut y1, mut y2) = (0.0f64, 0.0, 0.0, 0.0);
        let scale = 2f64.powi(23);
        let mut worst: f64 = 0.0;
        for k in 0..20_000 {
            let x = if k < 5_000 {
                9.81
            } else {
                9.81 + (k as f64 * 0.01).sin()
            };
            let y = f.step((x * scale) as i32, b0q, aq) as f64 / scale / 2f64.powi(20);
            let x = (x * scale) as i32 as f64 / scale;
            let yd = b0 * (x + 2.0 * x1 + x2) - a1 * y1 - a2 * y2;
            x2 = x1;
            x1 = x;
            y2 = y1;
            y1 = yd;
            worst = worst.max((y - yd).abs());
        }
        assert!(worst < 1e-7, "{worst}");
        // Constant input: exactly itself forever.
        let mut g = Butterworth::steady(12345);
        for _ in 0..1000 {
            assert_eq!(g.step(12345, b0q, aq), 12345 << 20);
        }
    }
}
