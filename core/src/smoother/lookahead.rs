//! An optional lookahead of k frames, for users who accept k frames of latency.
//!
//! The causal filter ([`Bell`]) runs on every frame as it arrives; frame k is output
//! when frame k + K is known, as the binomially weighted mean of the causal path over
//! frames k − K … k + K (a zero-phase smoothing of what the causal filter did, centred on
//! frame k), then levelled again (horizon lock) and put through the same crop guarantee
//! as the causal filter ([`Bell`]'s slerp toward p_k, the bisection's point), so the
//! guarantee is the same:
//!
//! ```text
//! c_j   causal orientation of frame j
//! v_k = c_k ⊗ exp( Σ_{j=k−K}^{k+K} w_j log(c_k* ⊗ c_j) / Σ w_j ),  w_j = C(2K, K + j − k)
//! ```
//!
//! (binomial weights: a Gaussian of σ = √(K/2) frames; frames missing at the ends of a
//! recording or after an IMU gap are left out of both sums). Bell et al.'s own extension
//! — project v_{k+a} = v_{k−1} ⊗ Δv_k^{a+1}, blend toward the velocity that reaches
//! p_{k+a} — measured worse than no lookahead at all on the simulated hover flight in
//! the previous version (`docs/ALGORITHMS.md` § Smoother): it pulls the camera toward
//! the physical path whenever a future crop protrudes. Smoothing the causal path instead can only remove
//! motion above the window's pass band, and the causal path it smooths already keeps the
//! crop inside, so the guarantee rarely has to act.
//!
//! Formats: the weights are exact integers (C(64, 32) < 2^61), the weighted sums of Q30
//! half-angle vectors are i128, the mean is saturated to Q30.
//!
//! The buffer holds up to `N` frames on each side (a const generic: no allocation); a
//! lookahead larger than `N` is [`SmootherError::LookaheadTooLarge`]. Frame k is output
//! when frame k + K is pushed, so the orientation source must still hold frame k then
//! (the host's 4096-entry timeline holds 4 s at 1 kHz). K = 0 is the causal filter.

use heapless::Deque;

use crate::camera::Camera;
use crate::math::{Quat, Vec3, Q30};
use crate::time::Instant;
use crate::warp::OrientationSource;

use super::bell::{Bell, BellParams, FrameOutput, NEAR_ROWS};
use super::crop::UNKNOWN;
use super::SmootherError;

/// A frame the lookahead has smoothed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Ready {
    /// The frame's first-row instant.
    pub t_frame: Instant,
    /// Its output (an error holds the virtual orientation, as in [`Bell::update`]).
    pub output: Result<FrameOutput, SmootherError>,
}

/// The filter with a lookahead of up to `N` frames.
#[derive(Debug, Clone)]
pub struct Lookahead<const N: usize> {
    bell: Bell,
    ahead: u16,
    /// The causal results of the frames after the next one to output (at most `ahead`).
    future: Deque<Ready, N>,
    /// The causal orientations of the last `ahead` frames output, oldest first.
    past: Deque<Quat, N>,
    /// The last orientation output (for the applied velocity).
    last_out: Option<Quat>,
    last: Option<Instant>,
    /// The source rows of the crop samples in the last output's guarantee: where the next
    /// one's row-time iterations start ([`super::Crop::evaluate_near`]).
    rows: [i32; NEAR_ROWS],
}

/// C(2K, r) for r = 0 … 2K (K ≤ 32: the largest, C(64, 32), is below 2^61; the running
/// product C(2K, r) · (2K − r) is below 2^67 and kept in u128).
fn binomial(two_k: u32, r: u32) -> i128 {
    let mut c: u128 = 1;
    for i in 0..r.min(two_k) {
        c = c * (two_k - i) as u128 / (i + 1) as u128;
    }
    c as i128
}

impl<const N: usize> Lookahead<N> {
    /// A filter that looks `ahead` frames ahead (0 ≤ ahead ≤ N, at most 32).
    pub fn new(camera: &Camera, params: &BellParams, ahead: u16) -> Result<Self, SmootherError> {
        let capacity = N.min(MAX_AHEAD as usize) as u16;
        if ahead > capacity {
            return Err(SmootherError::LookaheadTooLarge {
                requested: ahead,
                capacity,
            });
        }
        Ok(Self {
            bell: Bell::new(camera, params)?,
            ahead,
            future: Deque::new(),
            past: Deque::new(),
            last_out: None,
            last: None,
            rows: [UNKNOWN; NEAR_ROWS],
        })
    }

    /// The lookahead in frames (the latency).
    pub const fn ahead(&self) -> u16 {
        self.ahead
    }

    /// The inner causal filter.
    pub const fn bell(&self) -> &Bell {
        &self.bell
    }

    /// Takes the next frame (first-row instant `t_frame`, covered by `source`); returns
    /// the frame `ahead` frames back once there is one.
    pub fn push<O: OrientationSource + ?Sized>(
        &mut self,
        camera: &Camera,
        t_frame: Instant,
        source: &O,
    ) -> Result<Option<Ready>, SmootherError> {
        if self.last.is_some_and(|l| t_frame <= l) {
            return Err(SmootherError::NotIncreasing);
        }
        self.last = Some(t_frame);
        let causal = Ready {
            t_frame,
            output: self.bell.update(camera, t_frame, source),
        };
        if self.ahead == 0 {
            return Ok(Some(causal));
        }
        if self.future.len() < self.ahead as usize {
            // Capacity is N ≥ ahead: the push cannot fail here.
            let _ = self.future.push_back(causal);
            return Ok(None);
        }
        let Some(now) = self.future.pop_front() else {
            return Ok(None);
        };
        let _ = self.future.push_back(causal);
        Ok(Some(self.output(camera, now, source)))
    }

    /// Outputs the next buffered frame with what lookahead remains (at the end of a
    /// recording); `None` when the buffer is empty.
    pub fn flush<O: OrientationSource + ?Sized>(
        &mut self,
        camera: &Camera,
        source: &O,
    ) -> Option<Ready> {
        let now = self.future.pop_front()?;
        Some(self.output(camera, now, source))
    }

    /// The binomial mean of the causal path around `c` (frame k's causal orientation).
    fn smooth(&self, c: Quat) -> Quat {
        let k = self.ahead as u32;
        let cc = c.conj();
        let (mut acc, mut wsum) = ([0i128; 3], 0i128);
        // The frames come in order of their offset r (past: K − len … K − 1, then K, then
        // the future from K + 1), so each weight follows from the last by
        // C(2K, r + 1) = C(2K, r) (2K − r)/(r + 1), exact (the product is C(2K, r + 1)
        // (r + 1) < 2^67), instead of a product of r terms per frame. A frame the causal
        // filter held on (None) only advances r.
        let np = self.past.len() as u32; // ≤ K
        let mut r = k.saturating_sub(np);
        let mut w = binomial(2 * k, r);
        let mut add = |q: Option<Quat>| {
            if let Some(q) = q {
                for (a, x) in acc.iter_mut().zip(cc.mul(q).log().to_bits()) {
                    *a += w * x as i128;
                }
                wsum += w;
            }
            // r ≤ 2K here: at r = 2K the next weight is 0 and never used.
            w = w * (2 * k).saturating_sub(r) as i128 / (r + 1) as i128;
            r += 1;
        };
        for &q in self.past.iter() {
            add(Some(q));
        }
        add(Some(c));
        for f in self.future.iter() {
            add(f.output.ok().map(|o| o.orientation));
        }
        // wsum ≥ C(2K, K) ≥ 1; |mean| ≤ max |x| < 2^31.
        let mean = acc.map(|a| sat32_i128(a / wsum.max(1)));
        c.mul(Quat::exp(Vec3::<Q30>::from_bits(mean)))
    }

    fn output<O: OrientationSource + ?Sized>(
        &mut self,
        camera: &Camera,
        now: Ready,
        source: &O,
    ) -> Ready {
        let c = match now.output {
            Ok(c) => c,
            Err(e) => {
                // The causal filter held; the window restarts after the gap.
                self.past.clear();
                return Ready {
                    t_frame: now.t_frame,
                    output: Err(e),
                };
            }
        };
        let v = self
            .bell
            .params()
            .horizon
            .apply(self.smooth(c.orientation), source.up());
        let output = self
            .bell
            .guarantee(camera, now.t_frame, v, c.physical, source, &mut self.rows)
            .map(|(v, status, pull, overshoot)| {
                let velocity = self.last_out.map_or(c.velocity, |l| l.conj().mul(v));
                self.last_out = Some(v);
                FrameOutput {
                    orientation: v,
                    velocity,
                    pull,
                    status,
                    overshoot,
                    ..c
                }
            });
        if self.past.len() >= self.ahead as usize {
            let _ = self.past.pop_front();
        }
        let _ = self.past.push_back(c.orientation);
        Ready {
            t_frame: now.t_frame,
            output,
        }
    }
}

/// The largest lookahead (the binomial weights stay exact up to C(64, 32)).
pub const MAX_AHEAD: u16 = 32;

fn sat32_i128(v: i128) -> i32 {
    v.clamp(i32::MIN as i128, i32::MAX as i128) as i32
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::smoother::bell::tests::{camera, motion};
    use crate::smoother::CropStatus;
    use crate::warp::{FnSource, FrameWarp};

    /// The path (orientation, first-row instant) of a lookahead of `k` over 90 frames.
    fn run(k: u16) -> heapless::Vec<(Quat, Instant), 96> {
        let (cam, src) = (camera(), FnSource(motion));
        let mut la = Lookahead::<8>::new(&cam, &BellParams::default(), k).unwrap();
        let mut out = heapless::Vec::new();
        let mut take = |r: Ready| {
            let o = r.output.unwrap();
            assert_ne!(o.status, CropStatus::Infeasible);
            let _ = out.push((o.orientation, r.t_frame));
        };
        for i in 0..90 {
            let t = Instant::from_nanos(100_000_000 + i * 33_333_333);
            if let Some(r) = la.push(&cam, t, &src).unwrap() {
                take(r);
            }
        }
        while let Some(r) = la.flush(&cam, &src) {
            take(r);
        }
        out
    }

    #[test]
    fn the_lookahead_smooths_the_causal_path_and_keeps_the_crop() {
        let (cam, src) = (camera(), FnSource(motion));
        let crop = Bell::new(&cam, &BellParams::default()).unwrap();
        let (causal, smooth) = (run(0), run(3));
        assert_eq!((causal.len(), smooth.len()), (90, 90));
        // The pitch kinks of the causal path before the turn (frames 4–20, after the
        // start where the window is cut short): the frame-to-frame change of the pitch
        // velocity, a second difference, summed in square (its total variation would not
        // change: the velocity only decays there).
        let shake = |path: &[(Quat, Instant)]| -> f64 {
            let pitch =
                |a: &(Quat, Instant), b: &(Quat, Instant)| a.0.conj().mul(b.0).log().to_f64()[0];
            path.windows(3)
                .skip(4)
                .take(16)
                .map(|w| {
                    let d = pitch(&w[1], &w[2]) - pitch(&w[0], &w[1]);
                    d * d
                })
                .sum()
        };
        let (a, b) = (shake(&causal), shake(&smooth));
        // Measured: the lookahead keeps 35 % of the causal path's kink energy.
        assert!(b < 0.5 * a, "lookahead {b} vs causal {a}");
        for &(q, t) in smooth.iter() {
            let e = crop
                .crop()
                .evaluate(&FrameWarp::new(&cam, t, q, &src), true)
                .unwrap();
            assert!(e.fits && e.overshoot == 0, "{t:?}: {e:?}");
        }
    }
}
