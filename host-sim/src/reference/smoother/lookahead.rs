//! The lookahead in f64 (the core's `smoother::lookahead`): the causal filter runs on
//! every frame as it arrives; frame k is output when frame k + K is known, as the
//! binomially weighted mean of the causal path over frames k − K … k + K,
//!
//! ```text
//! v_k = c_k ⊗ exp( Σ w_j log(c_k* ⊗ c_j) / Σ w_j ),  w_j = C(2K, K + j − k)
//! ```
//!
//! levelled again (horizon lock) and put through the same crop guarantee.

use std::collections::VecDeque;

use nalgebra::UnitQuaternion;

use super::bell::{guarantee, RefBell, RefFrameOutput};
use super::{exp_half, log_half, Orientation};
use crate::reference::timeline::TimelineError;

/// The filter with `ahead` frames of lookahead.
#[derive(Debug, Clone)]
pub struct RefLookahead {
    /// The causal filter.
    pub bell: RefBell,
    /// Frames ahead.
    pub ahead: usize,
    future: VecDeque<RefReady>,
    past: VecDeque<UnitQuaternion<f64>>,
    last_out: Option<UnitQuaternion<f64>>,
}

/// A smoothed frame: (first-row instant, result).
pub type RefReady = (f64, Result<RefFrameOutput, TimelineError>);

/// C(2K, r).
fn binomial(two_k: usize, r: usize) -> f64 {
    (0..r.min(two_k)).fold(1.0, |c, i| c * (two_k - i) as f64 / (i + 1) as f64)
}

impl RefLookahead {
    /// With `ahead` frames of lookahead.
    pub fn new(bell: RefBell, ahead: usize) -> Self {
        Self {
            bell,
            ahead,
            future: VecDeque::new(),
            past: VecDeque::new(),
            last_out: None,
        }
    }

    /// Takes the next frame; returns the one `ahead` frames back when there is one.
    pub fn push(&mut self, t_frame: f64, orientation: Orientation<'_>) -> Option<RefReady> {
        let causal = (t_frame, self.bell.update(t_frame, orientation));
        if self.ahead == 0 {
            return Some(causal);
        }
        self.future.push_back(causal);
        if self.future.len() <= self.ahead {
            return None;
        }
        let now = self.future.pop_front()?;
        Some(self.output(now, orientation))
    }

    /// The next buffered frame with the lookahead that remains.
    pub fn flush(&mut self, orientation: Orientation<'_>) -> Option<RefReady> {
        let now = self.future.pop_front()?;
        Some(self.output(now, orientation))
    }

    fn smooth(&self, c: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
        let k = self.ahead;
        let ci = c.inverse();
        let (mut acc, mut wsum) = (nalgebra::Vector3::zeros(), 0.0);
        let mut add = |r: usize, q: &UnitQuaternion<f64>| {
            let w = binomial(2 * k, r);
            acc += log_half(&(ci * q)) * w;
            wsum += w;
        };
        let np = self.past.len();
        for (i, q) in self.past.iter().enumerate() {
            add(k - (np - i), q);
        }
        add(k, c);
        for (i, (_, r)) in self.future.iter().enumerate() {
            if let Ok(o) = r {
                add(k + 1 + i, &o.orientation);
            }
        }
        c * exp_half(&(acc / wsum))
    }

    fn output(&mut self, now: RefReady, orientation: Orientation<'_>) -> RefReady {
        let (t, c) = match now {
            (t, Ok(c)) => (t, c),
            (t, Err(e)) => {
                self.past.clear();
                return (t, Err(e));
            }
        };
        let v = self
            .bell
            .params
            .horizon
            .apply(self.smooth(&c.orientation), &self.bell.up);
        let out = guarantee(
            &self.bell.crop,
            &self.bell.camera,
            t,
            v,
            c.physical,
            orientation,
            self.bell.params.search_steps,
        )
        .map(|(v, status, pull, overshoot)| {
            let velocity = self.last_out.map_or(c.velocity, |l| l.inverse() * v);
            self.last_out = Some(v);
            RefFrameOutput {
                orientation: v,
                velocity,
                pull,
                status,
                overshoot,
                ..c
            }
        });
        if self.past.len() >= self.ahead {
            self.past.pop_front();
        }
        self.past.push_back(c.orientation);
        (t, out)
    }
}
