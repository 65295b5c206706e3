//! The non-linear virtual-camera filter of Bell, Troccoli & Pulli 2014, causal (zero
//! lookahead), with the hard crop guarantee.
//!
//! Per frame k (`docs/ALGORITHMS.md` § Smoother), with p_k the physical orientation at
//! the frame's middle row (row (H − 1)/2, solved on the camera's row clock):
//!
//! ```text
//! Δp_k = least-squares slope of p over [t_mid − n T, t_mid], m samples   ([`velocity`])
//!        (T = t_k − t_{k−1}; m = 2 is the n-interval mean (p(t_mid − nT)* ⊗ p_k)^(1/n),
//!        and n = 1, m = 2 Bell's p_{k−1}* ⊗ p_k)
//! v̂_k  = v_{k−1} ⊗ Δv_{k−1}                              prediction
//! ω    = protrusion of the crop of v̂_k into the outer band (0 inside the inner region)
//! Δv_k = slerp(I, Δv_{k−1}, d)                if ω = 0   (decay: the tripod feel)
//!      = slerp(Δp_k, Δv_{k−1}, α), α = α_max − (α_max − α_min) min(ω, 1)^β  otherwise
//! v_k  = horizon(v_{k−1} ⊗ Δv_k)                          (horizon lock, when on)
//! guarantee: if the crop of v_k does not fit in the frame (less the guard),
//!      v_k = slerp(v_k, p_k, f) with the smallest f ∈ (0, 1] that fits on the grid of
//!      `search_steps` halvings (f = j 2^−steps, the point the bisection returns: f fits,
//!      f − 2^−steps does not), found by an interpolating search ([`Bell`]'s
//!      `guarantee`); if p_k itself does not fit, v_k = p_k and the frame is reported
//!      infeasible
//! Δv_k = v_{k−1}* ⊗ v_k                                   the velocity actually applied
//! ```
//!
//! The first frame starts on the physical orientation; the second takes the physical
//! velocity as Δv_1's predecessor (a camera already turning is not first stopped).
//! Storing the
//! applied velocity (rather than the filter's proposal) lets a clamped camera keep the
//! speed the frame edge forced on it instead of being dragged along it frame by frame.
//!
//! A frame whose rows the orientation source does not cover is an error
//! ([`SmootherError::Orientation`]); the documented fallback is to hold: the virtual
//! orientation stays, the velocity is set to zero and the next frame takes no physical
//! velocity (Δp = I), so a caller that shows the held orientation (or skips the frame)
//! never shows an unverified crop.
//!
//! | quantity | format |
//! |---|---|
//! | v, p, Δv, Δp | [`Quat`] (Q30 components) |
//! | d, α, ω, f | Q30 in [0, 1] (ω saturates below 2) |
//! | β | integer 1..=8 (ω^β by repeated Q30 products) |
//!
//! [`velocity`]: super::velocity

use crate::camera::{Camera, PX_FRAC};
use crate::math::q::mul_q30;
use crate::math::{Quat, Q30};
use crate::time::Instant;
use crate::warp::{FrameWarp, OrientationSource};

use super::crop::{Crop, CropParams, UNKNOWN};
use super::horizon::HorizonLock;
use super::velocity::physical_velocity;
use super::{unit_fraction, CropStatus, SmootherError, ONE};

/// Samples whose source rows the guarantee's search carries from one test to the next
/// (the default crop has 80; samples beyond start from the edge's extrapolation).
pub(crate) const NEAR_ROWS: usize = 128;

/// The filter's parameters. Defaults are binary fractions (`docs/ALGORITHMS.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct BellParams {
    /// The crop and its test.
    pub crop: CropParams,
    /// d: the per-frame decay of the virtual velocity inside the inner region, [0, 1]
    /// (default 7/8).
    pub damping: Q30,
    /// β: α = α_max − (α_max − α_min) ω^β, 1..=8 (default 1; with α_min = 0 and
    /// α_max = 1 it is Bell et al.'s α = 1 − ω^β).
    pub beta: u8,
    /// Halvings of the guarantee's search along slerp(v, p), 1..=30 (default 12:
    /// f to 1/4096 of the way).
    pub search_steps: u8,
    /// α at ω = 1, the crop on the frame edge (default 1/2).
    pub alpha_min: Q30,
    /// α as the crop leaves the inner region, ω → 0 (default 3/4).
    pub alpha_max: Q30,
    /// n: the physical velocity is the slope over the last n frame intervals,
    /// T = t_k − t_{k−1}, 1..=8 (default 4).
    pub velocity_frames: u8,
    /// m: orientations the slope is fitted to, 2..=16 (default 8; 2 is the n-interval
    /// mean (p(t_mid − n T)* ⊗ p_k)^(1/n), and with n = 1 Bell's p_{k−1}* ⊗ p_k).
    pub velocity_samples: u8,
    /// Horizon lock.
    pub horizon: HorizonLock,
}

impl BellParams {
    /// Defaults with the crop `crop`.
    pub const fn with_crop(crop: CropParams) -> Self {
        Self {
            crop,
            damping: Q30::from_bits(7 << 27),
            beta: 1,
            search_steps: 12,
            alpha_min: Q30::from_bits(1 << 29),
            alpha_max: Q30::from_bits(3 << 28),
            velocity_frames: 4,
            velocity_samples: 8,
            horizon: HorizonLock::Off,
        }
    }

    fn check(&self) -> Result<(), SmootherError> {
        unit_fraction(self.damping.to_bits())?;
        let (lo, hi) = (
            unit_fraction(self.alpha_min.to_bits())?,
            unit_fraction(self.alpha_max.to_bits())?,
        );
        if lo > hi
            || !(1..=8).contains(&self.beta)
            || !(1..=30).contains(&self.search_steps)
            || !(1..=8).contains(&self.velocity_frames)
            || !(2..=16).contains(&self.velocity_samples)
        {
            return Err(SmootherError::BadParameter);
        }
        Ok(())
    }
}

impl Default for BellParams {
    fn default() -> Self {
        Self::with_crop(CropParams::default())
    }
}

/// What the filter did on one frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct FrameOutput {
    /// The virtual orientation R_v for the frame's warp.
    pub orientation: Quat,
    /// The physical orientation p_k at the middle row.
    pub physical: Quat,
    /// The applied per-frame velocity Δv_k.
    pub velocity: Quat,
    /// ω of the prediction (Q30; 0 inside the inner region).
    pub protrusion: i32,
    /// The weight α used (Q30); the damping d when the prediction was inside.
    pub alpha: i32,
    /// The guarantee's slerp fraction toward p (Q30; 0 when nothing was needed).
    pub pull: i32,
    /// What the guarantee did.
    pub status: CropStatus,
    /// Overshoot beyond the frame edge of the orientation used (Px raw; 0 unless
    /// [`CropStatus::Infeasible`]).
    pub overshoot: i32,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
struct State {
    v: Quat,
    dv: Quat,
    /// None after a hold: the next frame takes no physical velocity.
    p: Option<Quat>,
    t: Instant,
    /// Δv is known (false after the first frame and after a hold: the next frame
    /// starts with the physical velocity).
    moving: bool,
}

/// The filter (zero lookahead; [`super::Lookahead`] adds k frames).
#[derive(Debug, Clone)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Bell {
    crop: Crop,
    params: BellParams,
    state: Option<State>,
    /// The source rows of the crop samples in the last test (px raw, [`UNKNOWN`] before
    /// any): where the next test's row-time iterations start ([`Crop::evaluate_near`]).
    /// Only a starting point: no verdict depends on it beyond the solver's tolerance.
    rows: [i32; NEAR_ROWS],
}

impl Bell {
    /// A filter for `camera`; errors name the bad parameter.
    pub fn new(camera: &Camera, params: &BellParams) -> Result<Self, SmootherError> {
        params.check()?;
        Ok(Self {
            crop: Crop::new(camera, &params.crop)?,
            params: *params,
            state: None,
            rows: [UNKNOWN; NEAR_ROWS],
        })
    }

    /// The parameters.
    pub const fn params(&self) -> &BellParams {
        &self.params
    }

    /// The crop.
    pub const fn crop(&self) -> &Crop {
        &self.crop
    }

    /// The last virtual orientation (held through a frame without IMU coverage).
    pub fn virtual_orientation(&self) -> Option<Quat> {
        self.state.map(|s| s.v)
    }

    /// Forgets everything: the next frame starts on the physical orientation.
    pub fn reset(&mut self) {
        self.state = None;
        self.rows = [UNKNOWN; NEAR_ROWS];
    }

    /// The instant of the middle row (H − 1)/2 of the frame starting at `t_frame`.
    pub fn middle_row_time(camera: &Camera, t_frame: Instant) -> Instant {
        camera.row_time(t_frame, ((camera.height() as i32 - 1) << PX_FRAC) / 2)
    }

    /// Smooths the frame whose first-read row starts at `t_frame`. The source must cover
    /// the frame's [`Camera::lookup_span`].
    pub fn update<O: OrientationSource + ?Sized>(
        &mut self,
        camera: &Camera,
        t_frame: Instant,
        source: &O,
    ) -> Result<FrameOutput, SmootherError> {
        if let Some(s) = self.state {
            if t_frame <= s.t {
                return Err(SmootherError::NotIncreasing);
            }
        }
        match self.try_step(camera, t_frame, source) {
            Ok(o) => Ok(o),
            Err(e) => {
                // Hold: keep v, drop the velocity, take no physical velocity next time.
                if let Some(s) = self.state.as_mut() {
                    s.dv = Quat::IDENTITY;
                    s.p = None;
                    s.t = t_frame;
                    s.moving = false;
                }
                Err(e)
            }
        }
    }

    fn try_step<O: OrientationSource + ?Sized>(
        &mut self,
        camera: &Camera,
        t_frame: Instant,
        source: &O,
    ) -> Result<FrameOutput, SmootherError> {
        let t_mid = Self::middle_row_time(camera, t_frame);
        let p = source.orientation_at(t_mid)?;
        let (v_prev, dv_prev, p_prev, moving) = match self.state {
            Some(s) => (s.v, s.dv, s.p, s.moving),
            None => (p, Quat::IDENTITY, Some(p), false),
        };
        let mut dp = p_prev.map_or(Quat::IDENTITY, |q| q.conj().mul(p));
        if let (Some(s), true) = (self.state, p_prev.is_some()) {
            // The slope over n frame intervals; before the source reaches that far back,
            // the one-frame velocity.
            let period = t_frame.duration_since(s.t).nanos();
            if let Some(v) = physical_velocity(
                source,
                t_mid,
                p,
                period,
                self.params.velocity_frames,
                self.params.velocity_samples,
            ) {
                dp = v;
            }
        }
        let first = self.state.is_none();
        // A filter that has no velocity yet starts with the physical one.
        let dv_prev = if moving || first { dv_prev } else { dp };
        let (dv, protrusion, alpha) = if first {
            (Quat::IDENTITY, 0, ONE)
        } else {
            // Only ω of the prediction is used: its test may stop once ω saturates. Its
            // samples start from the last test's rows (the last frame's), and the
            // guarantee's first test from these.
            let warp = FrameWarp::new(camera, t_frame, v_prev.mul(dv_prev), source);
            let protrusion = self.crop.protrusion_near(&warp, &mut self.rows)?;
            if protrusion == 0 {
                let d = self.params.damping;
                (Quat::IDENTITY.slerp(dv_prev, d), 0, d.to_bits())
            } else {
                let w = protrusion.min(ONE);
                let mut pw = w;
                for _ in 1..self.params.beta {
                    pw = mul_q30(pw, w);
                }
                // Bell's α = 1 − ω^β mapped onto [α_min, α_max]: α_max − (α_max − α_min) ω^β.
                // 0 ≤ α_max − α_min ≤ 1 (checked) and ω^β ∈ [0, 1]: the product is at most
                // α_max − α_min, so α stays in [α_min, α_max].
                let (lo, hi) = (
                    self.params.alpha_min.to_bits(),
                    self.params.alpha_max.to_bits(),
                );
                let alpha = hi - mul_q30(hi - lo, pw);
                (dp.slerp(dv_prev, Q30::from_bits(alpha)), protrusion, alpha)
            }
        };
        let v = self.params.horizon.apply(v_prev.mul(dv), source.up());
        let (v, status, pull, overshoot) = guarantee(
            &self.crop,
            self.params.search_steps,
            camera,
            t_frame,
            (v, p),
            source,
            &mut self.rows,
        )?;
        let applied = v_prev.conj().mul(v);
        self.state = Some(State {
            v,
            dv: applied,
            p: Some(p),
            t: t_frame,
            moving: !first,
        });
        Ok(FrameOutput {
            orientation: v,
            physical: p,
            velocity: applied,
            protrusion,
            alpha,
            pull,
            status,
            overshoot,
        })
    }

    /// The crop guarantee: `v` if its crop fits, else the nearest orientation along
    /// slerp(v, p) that fits, else `p` (infeasible). `rows` holds the source rows of a
    /// test of a nearby orientation (see [`Crop::evaluate_near`]; [`UNKNOWN`] where
    /// none): every test starts from the rows of the last one, and `rows` receives them.
    pub(crate) fn guarantee<O: OrientationSource + ?Sized>(
        &self,
        camera: &Camera,
        t_frame: Instant,
        v: Quat,
        p: Quat,
        source: &O,
        rows: &mut [i32],
    ) -> Result<(Quat, CropStatus, i32, i32), SmootherError> {
        guarantee(
            &self.crop,
            self.params.search_steps,
            camera,
            t_frame,
            (v, p),
            source,
            rows,
        )
    }
}

/// [`Bell::guarantee`] on the crop and the search's halvings `steps` alone, so that the
/// filter can hand it its own `rows` without a copy. `path` is (v, p).
fn guarantee<O: OrientationSource + ?Sized>(
    crop: &Crop,
    steps: u8,
    camera: &Camera,
    t_frame: Instant,
    path: (Quat, Quat),
    source: &O,
    rows: &mut [i32],
) -> Result<(Quat, CropStatus, i32, i32), SmootherError> {
    let (v, p) = path;
    let at = |q: Quat, full: bool, rows: &mut [i32]| {
        let warp = FrameWarp::new(camera, t_frame, q, source);
        crop.evaluate_near(&warp, full, rows)
    };
    let at_v = at(v, false, rows)?;
    if at_v.fits {
        return Ok((v, CropStatus::Inside, 0, 0));
    }
    let at_p = at(p, true, rows)?;
    if !at_p.fits {
        return Ok((p, CropStatus::Infeasible, ONE, at_p.overshoot));
    }
    // The search for f on the bisection's grid f = j δ, δ = 2^−steps: the answer is the
    // grid point hi whose crop fits while that of hi − δ does not (lo) — what the
    // bisection of `search_steps` halvings returns whenever fitting is monotone along
    // slerp(v, p), as it is for a rotation toward the physical camera. Instead of
    // halving, each step tests the grid point just past the linear crossing of the
    // crop's signed distance from fitting (CropEval::worst: > 0 at lo, ≤ 0 at hi),
    //
    //     j = ⌈n w_lo / (w_lo − w_hi)⌉, clamped to 1 … n − 1   (n = (hi − lo)/δ cells),
    //
    // which is nearly linear in f over a small rotation: typically the first point
    // fits and the one below it does not, two tests where the bisection needs twelve.
    // A step that leaves more than half the bracket, or a distance that is not known
    // (a sample out of range or not converged), makes the next step a halving, so the
    // search never takes more than about twice the bisection's steps. Each rejected f
    // is usually rejected by the same sample as the last rejection (the crop pokes out
    // at one corner or edge): that sample is tried first, from the source row it had,
    // and a full test runs only when it fits. Only a full test ever accepts an f, so
    // the accepted orientation is verified like every other; the quick test only skips
    // the rest of a test that fails anyway. Every test starts its samples from the rows
    // of the last one (the orientations tested are ever closer).
    let delta = ONE >> steps; // steps ≤ 30: δ ≥ 1
    let mut last_failed = at_v.failed;
    let (mut lo, mut hi) = (0i32, ONE);
    let (mut w_lo, mut w_hi) = (at_v.worst as i64, at_p.worst as i64);
    let mut halve = false;
    // A halving at least every other step: 2 steps + 2 always close the bracket.
    for _ in 0..2 * steps as u32 + 2 {
        let width = hi - lo;
        if width <= delta {
            break;
        }
        let cells = (width / delta) as i64; // ≥ 2
        let j = if halve || w_lo == i32::MAX as i64 || w_lo <= 0 || w_hi > 0 {
            cells / 2
        } else {
            // cells ≤ 2^30 and |w| < 2^31: the products are below 2^62.
            let den = w_lo - w_hi;
            ((cells * w_lo + den - 1) / den).clamp(1, cells - 1)
        };
        let mid = lo + j as i32 * delta;
        let q = v.slerp(p, Q30::from_bits(mid));
        let mut rejected = None;
        if let Some((i, row)) = last_failed {
            let warp = FrameWarp::new(camera, t_frame, q, source);
            let w = crop.sample_worst(&warp, i, row)?;
            if w > 0 {
                rejected = Some(w);
            }
        }
        let (fits, w) = match rejected {
            Some(w) => (false, w),
            None => {
                let e = at(q, false, rows)?;
                if !e.fits {
                    last_failed = e.failed;
                }
                (e.fits, e.worst)
            }
        };
        if fits {
            (hi, w_hi) = (mid, w as i64);
        } else {
            (lo, w_lo) = (mid, w as i64);
        }
        halve = !halve && hi - lo > width / 2;
    }
    let q = if hi == ONE {
        p
    } else {
        v.slerp(p, Q30::from_bits(hi))
    };
    Ok((q, CropStatus::Clamped, hi, 0))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::camera::CameraConfig;
    use crate::math::Vec3;
    use crate::smoother::Lookahead;
    use crate::timeline::TimelineError;
    use crate::warp::FnSource;

    pub(crate) fn camera() -> Camera {
        let mut c = CameraConfig::pinhole(1280, 720, 900.0, 900.0, 639.5, 359.5);
        c.readout_time = 0.02;
        c.frame_period = Some(1.0 / 30.0);
        Camera::new(&c).unwrap()
    }

    /// A yaw turn of 1 rad/s from t = 1 s to 2 s with a 0.5° 12 Hz shake on pitch;
    /// nothing before t = 0.
    pub(crate) fn motion(t: Instant) -> Result<Quat, TimelineError> {
        let s = t.as_secs_f64();
        if s < 0.0 {
            return Err(TimelineError::TooOld);
        }
        let yaw = s.clamp(1.0, 2.0) - 1.0;
        let shake = 0.5f64.to_radians() * libm_sin(2.0 * core::f64::consts::PI * 12.0 * s);
        Ok(Quat::exp(Vec3::<Q30>::from_f64([
            shake / 2.0,
            yaw / 2.0,
            0.0,
        ])))
    }

    fn libm_sin(x: f64) -> f64 {
        // Taylor with range reduction, enough for a test signal.
        let tau = 2.0 * core::f64::consts::PI;
        let mut r = x % tau;
        if r > core::f64::consts::PI {
            r -= tau;
        }
        let r2 = r * r;
        r * (1.0 - r2 / 6.0 * (1.0 - r2 / 20.0 * (1.0 - r2 / 42.0 * (1.0 - r2 / 72.0))))
    }

    #[test]
    fn the_crop_never_leaves_the_frame_and_the_shake_is_removed() {
        let cam = camera();
        let src = FnSource(motion);
        let mut f = Bell::new(&cam, &BellParams::default()).unwrap();
        let (mut clamped, mut shake_in, mut shake_out) = (0, 0.0f64, 0.0f64);
        let mut prev: Option<(Quat, Quat)> = None;
        for k in 0..90 {
            let t = Instant::from_nanos(100_000_000 + k * 33_333_333);
            let o = f.update(&cam, t, &src).unwrap();
            assert_ne!(o.status, CropStatus::Infeasible);
            clamped += (o.status == CropStatus::Clamped) as u32;
            // Every output orientation keeps the crop inside the frame (guard included).
            let e = f
                .crop()
                .evaluate(&FrameWarp::new(&cam, t, o.orientation, &src), true)
                .unwrap();
            assert!(e.fits && e.overshoot == 0, "frame {k}: {e:?}");
            if let Some((pv, pp)) = prev {
                if k < 25 {
                    // Before the turn: pitch velocity of the output vs the camera.
                    shake_out += pv.conj().mul(o.orientation).log().to_f64()[0].abs();
                    shake_in += pp.conj().mul(o.physical).log().to_f64()[0].abs();
                }
            }
            prev = Some((o.orientation, o.physical));
        }
        // A 57° turn at 1 rad/s with ±8° of slack: the virtual camera must follow.
        let last = f.virtual_orientation().unwrap().to_f64();
        assert!(
            (2.0 * last[2].atan2(last[0]) - 1.0).abs() < 0.15,
            "{last:?}"
        );
        // Measured: the output keeps 9 % of the pitch shake before the turn.
        assert!(shake_out < 0.25 * shake_in, "{shake_out} vs {shake_in}");
        let _ = clamped;
    }

    #[test]
    fn a_frame_without_imu_is_an_error_and_the_orientation_holds() {
        let cam = camera();
        let src = FnSource(motion);
        let mut f = Bell::new(&cam, &BellParams::default()).unwrap();
        // Before the IMU: an error, no state.
        let e = f.update(&cam, Instant::from_nanos(-50_000_000), &src);
        assert!(matches!(e, Err(SmootherError::Orientation(_))));
        assert_eq!(f.virtual_orientation(), None);
        let a = f
            .update(&cam, Instant::from_nanos(100_000_000), &src)
            .unwrap();
        // A source that has lost the IMU: the orientation holds.
        let none = FnSource(|_| -> Result<Quat, TimelineError> { Err(TimelineError::NotYet) });
        let e = f.update(&cam, Instant::from_nanos(133_333_333), &none);
        assert_eq!(e, Err(SmootherError::Orientation(TimelineError::NotYet)));
        assert_eq!(f.virtual_orientation(), Some(a.orientation));
        // Time must increase.
        assert_eq!(
            f.update(&cam, Instant::from_nanos(100_000_000), &src),
            Err(SmootherError::NotIncreasing)
        );
        let b = f
            .update(&cam, Instant::from_nanos(166_666_666), &src)
            .unwrap();
        assert_ne!(b.status, CropStatus::Infeasible);
    }

    #[test]
    fn bad_parameters_and_lookahead_beyond_capacity_are_errors() {
        let cam = camera();
        let p = BellParams {
            beta: 0,
            ..BellParams::default()
        };
        assert_eq!(Bell::new(&cam, &p).err(), Some(SmootherError::BadParameter));
        let p = BellParams {
            alpha_min: Q30::from_num(0.9),
            alpha_max: Q30::from_num(0.8),
            ..BellParams::default()
        };
        assert_eq!(Bell::new(&cam, &p).err(), Some(SmootherError::BadParameter));
        let mut p = BellParams::default();
        p.crop.margin = Q30::from_num(0.5);
        assert_eq!(
            Bell::new(&cam, &p).err(),
            Some(SmootherError::MarginOutOfRange)
        );
        assert_eq!(
            Lookahead::<8>::new(&cam, &BellParams::default(), 9).err(),
            Some(SmootherError::LookaheadTooLarge {
                requested: 9,
                capacity: 8
            })
        );
        // A lookahead of 3 outputs frame k when frame k + 3 arrives, then flushes.
        let src = FnSource(motion);
        let mut la = Lookahead::<8>::new(&cam, &BellParams::default(), 3).unwrap();
        let ts: [i64; 6] = core::array::from_fn(|k| 100_000_000 + k as i64 * 33_333_333);
        let mut got = 0;
        for (k, &t) in ts.iter().enumerate() {
            let r = la.push(&cam, Instant::from_nanos(t), &src).unwrap();
            assert_eq!(r.is_some(), k >= 3);
            if let Some(r) = r {
                assert_eq!(r.t_frame.nanos(), ts[k - 3]);
                assert!(r.output.is_ok());
                got += 1;
            }
        }
        while let Some(r) = la.flush(&cam, &src) {
            assert!(r.output.is_ok());
            got += 1;
        }
        assert_eq!(got, 6);
    }

    /// The guarantee's interpolating search returns the point of the plain bisection (12
    /// halvings, each a full crop test) on rotations of up to 10° per axis away from the
    /// physical camera, at a 2 rad/s turn with a lens.
    #[test]
    fn the_search_returns_the_bisections_point() {
        let mut c = CameraConfig::pinhole(1280, 720, 900.0, 900.0, 639.5, 359.5);
        c.readout_time = 0.02;
        c.distortion = [-0.05, 0.01];
        let cam = Camera::new(&c).unwrap();
        let src = FnSource(|t: Instant| -> Result<Quat, TimelineError> {
            let s = t.as_secs_f64();
            let shake = 0.003 * libm_sin(2.0 * core::f64::consts::PI * 17.0 * s);
            Ok(Quat::exp(Vec3::<Q30>::from_f64([
                shake + 0.4 * s,
                s,
                0.5 * shake - 0.2 * s,
            ])))
        });
        let f = Bell::new(&cam, &BellParams::default()).unwrap();
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let mut clamped = 0;
        for k in 0..60 {
            let t = Instant::from_nanos(100_000_000 + k * 8_333_333);
            let p = src.orientation_at(Bell::middle_row_time(&cam, t)).unwrap();
            let v = p.mul(Quat::exp(Vec3::<Q30>::from_f64([
                0.1 * rnd(),
                0.1 * rnd(),
                0.1 * rnd(),
            ])));
            let mut rows = [UNKNOWN; NEAR_ROWS];
            let (q, status, pull, _) = f.guarantee(&cam, t, v, p, &src, &mut rows).unwrap();
            let fits = |q: Quat| {
                f.crop()
                    .evaluate(&FrameWarp::new(&cam, t, q, &src), true)
                    .unwrap()
                    .fits
            };
            assert!(fits(q), "frame {k}");
            if status != CropStatus::Clamped {
                continue;
            }
            clamped += 1;
            let (mut lo, mut hi) = (0i32, ONE);
            for _ in 0..12 {
                let mid = lo + (hi - lo) / 2;
                if fits(v.slerp(p, Q30::from_bits(mid))) {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            assert_eq!(pull, hi, "frame {k}");
        }
        assert!(clamped > 40, "{clamped}");
    }
}
