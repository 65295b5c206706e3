//! The [`Stabilizer`]: IMU samples and frame starts in, one warp table per frame out, in
//! fixed memory, with every fault counted, logged and answered by a safe warp.
//!
//! ```text
//! IMU IRQ ──ImuInput──▶ spsc queue ──▶ Stabilizer::drain ─┐   timer extension (wraps)
//!                                                          ├─▶ calibration → filter → timeline
//! VSYNC IRQ ──timer_us──▶ spsc queue ──▶ frame_start ─────┘
//! main loop: Stabilizer::service(now_us) ──▶ FrameOutput { source: Fresh | LastGood | Identity, table, warp }
//!            FrameOutput::mesh() ──stream_gwmt──▶ GWMT bytes (a fresh frame's exact vertices, a fallback's strips)
//! ```
//!
//! The IMU side is [`ImuLink`] ([`fifo_in`]): it reads the ICM-42688-P's FIFO,
//! stamps the samples on the µs timer and queues them, FSYNC-tagged samples also as
//! frame starts; [`stream_gwmt`] ([`wire_out`]) sends a finished frame's table in the
//! GWMT wire format, row by row.
//!
//! The queues are `heapless::spsc::Queue`s owned by the firmware (statics split into a
//! producer for the interrupt and a consumer for the main loop); the Stabilizer takes
//! the consumers in [`Stabilizer::drain`]. Timestamps are readings of one free-running
//! 32-bit µs timer; the Stabilizer extends them itself, tolerating a VSYNC stamp that is
//! a little older than the newest IMU sample (the two interrupts race).
//!
//! A frame's table is built once the timeline covers the frame's
//! [`lookup_span`](crate::camera::Camera::lookup_span) (the IMU must have reached the
//! end of the readout). Faults and their answers:
//!
//! | fault | detected | answer |
//! | --- | --- | --- |
//! | SPI error | [`ImuInput::BusError`] from the driver loop | counted; samples continue |
//! | FIFO overflow | [`ImuInput::FifoOverflow`] | counted; the gap is a filter gap |
//! | stalled IMU | no sample for `stall_timeout_us` while a frame waits | fallback table |
//! | missing VSYNC | interval > 1.5 × `frame_period_us` | counted (frames lost) |
//! | timer wrap | the 32-bit µs timer passes 2³² | counted; time stays monotonic |
//! | frame superseded | a VSYNC while the previous frame still waits | fallback table |
//! | warp error | the strip build fails | fallback table |
//! | smoother error | the virtual camera cannot step (e.g. a frame not after the last) | fallback table; the filter holds its orientation |
//! | crop infeasible | not even the physical orientation keeps the crop inside the frame | counted; the physical orientation's table |
//!
//! The fallback is the last good table while it is at most `hold_frames` frames old,
//! else the identity (no correction): never a table built from wrong orientations.
//!
//! The timeline holds the camera's motion, not the filter's attitude
//! ([`CameraMotion`]): the strapdown of the bias-corrected gyro, so that the filter's
//! gravity corrections never show as image motion; the filter's gravity reaches the
//! virtual camera only through the timeline's up direction (the horizon lock). The
//! virtual camera ([`VirtualCamera`]) is Bell et al.'s non-linear filter with the crop
//! guarantee ([`crate::smoother::Bell`], zero lookahead: no frame is buffered), or locked
//! to the first frame's mid-readout orientation.

pub mod fifo_in;
pub mod model_id;
pub mod wire_out;

pub use fifo_in::{start_imu, FifoRead, ImuLink, LinkFaults};
pub use model_id::model_id;
pub use wire_out::{stream_gwmt, MeshSource, StreamError};

use heapless::spsc::Consumer;

use crate::camera::Camera;
use crate::fusion::{AnyFilter, CameraMotion, FilterKind, FusionParams, OrientationFilter};
use crate::imu::{AccelRange, Calibration, GyroRange, LowpassInverse, RawSample};
use crate::math::Quat;
use crate::smoother::{Bell, BellParams, CropStatus, SmootherError};
use crate::time::{Duration, Instant};
use crate::timeline::{TimeMap, Timeline, TimelineError};
use crate::warp::{FnSource, FrameWarp, StripTable, WarpError};

/// One IMU reading as the driver loop delivers it: the µs timer and the raw counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct RawReading {
    /// Free-running 32-bit µs timer at the sample.
    pub timer_us: u32,
    /// Gyro counts, sensor axes.
    pub gyro: [i16; 3],
    /// Accelerometer counts, sensor axes.
    pub accel: [i16; 3],
}

/// What the IMU interrupt puts in the queue.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ImuInput {
    /// A sample.
    Sample(RawReading),
    /// A bus (SPI/I²C) transfer failed.
    BusError,
    /// The sensor's FIFO overflowed (samples were lost).
    FifoOverflow,
}

/// Settings of a [`Stabilizer`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StabilizerConfig {
    /// Gyro full-scale setting of the raw counts.
    pub gyro_range: GyroRange,
    /// Accelerometer full-scale setting.
    pub accel_range: AccelRange,
    /// IMU → camera calibration.
    pub calibration: Calibration,
    /// The orientation filter.
    pub filter: FilterKind,
    /// Online gyro-bias estimation at rest.
    pub rest_bias: bool,
    /// Camera → IMU clock map.
    pub time_map: TimeMap,
    /// The IMU counts as stalled after this long without a sample, µs.
    pub stall_timeout_us: u32,
    /// Nominal frame period, µs (0: do not check for missing VSYNC).
    pub frame_period_us: u32,
    /// The last good table stands in for at most this many frames, then the identity.
    pub hold_frames: u32,
    /// The virtual camera.
    pub virtual_camera: VirtualCamera,
}

/// The virtual camera the output view looks along.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum VirtualCamera {
    /// The orientation at the first frame's mid-readout, held: a tripod (the crop leaves
    /// the frame as soon as the camera turns further than the margin).
    Lock,
    /// Bell, Troccoli & Pulli's non-linear filter with the crop guarantee, zero
    /// lookahead ([`Bell`]).
    Bell(BellParams),
}

/// Why a [`Stabilizer`] cannot be built.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ConfigError {
    /// The strips do not fit the image (0, or more than its height).
    Strips(WarpError),
    /// The smoother's parameters are out of range.
    Smoother(SmootherError),
}

impl core::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Strips(e) => write!(f, "strip table: {e}"),
            Self::Smoother(e) => write!(f, "virtual camera: {e}"),
        }
    }
}

impl core::error::Error for ConfigError {}

impl Default for StabilizerConfig {
    /// ±2000 °/s, ±16 g, identity calibration, Mahony with rest bias, 20 ms stall
    /// timeout, 30 fps, hold the last good table for 3 frames, Bell's filter with a 10 %
    /// crop per side.
    fn default() -> Self {
        Self {
            gyro_range: GyroRange::Dps2000,
            accel_range: AccelRange::G16,
            calibration: Calibration::IDENTITY,
            filter: FilterKind::Mahony,
            rest_bias: true,
            time_map: TimeMap::default(),
            stall_timeout_us: 20_000,
            frame_period_us: 33_333,
            hold_frames: 3,
            virtual_camera: VirtualCamera::Bell(BellParams::default()),
        }
    }
}

/// Fault counters (all saturating).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Faults {
    /// Bus errors reported by the driver loop.
    pub bus_errors: u32,
    /// FIFO overflows.
    pub fifo_overflows: u32,
    /// Samples the filter rejected (time not increasing).
    pub rejected_samples: u32,
    /// Orientations the timeline refused.
    pub timeline_errors: u32,
    /// Stall episodes (no sample for longer than the timeout while a frame waited).
    pub imu_stalls: u32,
    /// Frames whose VSYNC never came (from the intervals).
    pub missing_vsync: u32,
    /// Frames superseded by the next VSYNC before their table could be built.
    pub superseded_frames: u32,
    /// Frames whose warp could not be built: the strips failed, or the timeline did not
    /// hold the frame's first lookups.
    pub warp_errors: u32,
    /// Frames the virtual camera could not step (it held its orientation).
    pub smoother_errors: u32,
    /// Frames on which not even the physical orientation kept the crop inside the frame
    /// (a rolling-shutter stretch larger than the margin): the table shows pixels from
    /// outside the frame, by the smoother's reported overshoot.
    pub crop_infeasible: u32,
    /// Wraps of the 32-bit µs timer.
    pub timer_wraps: u32,
    /// Frames answered with a fallback table.
    pub fallbacks: u32,
}

/// Where a frame's table came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum WarpSource {
    /// Built for this frame.
    Fresh,
    /// The last good table (a fault prevented a fresh one).
    LastGood,
    /// No correction (no recent good table).
    Identity,
}

/// A finished frame.
#[derive(Debug, Clone, Copy)]
pub struct FrameOutput<'a, const T: usize, const S: usize> {
    /// Frame number (counting VSYNCs from 0).
    pub frame: u32,
    /// The frame's VSYNC instant (extended timer).
    pub t_frame: Instant,
    /// Where the table came from.
    pub source: WarpSource,
    /// The strip table (this frame's when fresh, else the fallback's).
    pub table: &'a StripTable<S>,
    /// A fresh frame's warp problem — the camera, `t_frame`, the virtual orientation and
    /// the timeline it was built from — for its exact mesh; `None` for a fallback.
    pub warp: Option<FrameWarp<'a, Timeline<T>>>,
    /// The camera.
    pub camera: &'a Camera,
}

impl<'a, const T: usize, const S: usize> FrameOutput<'a, T, S> {
    /// The mesh to send ([`stream_gwmt`]): a fresh frame's exact vertices, solved per
    /// vertex from the timeline, or a fallback's strips ([`wire_out`]).
    pub fn mesh(&self) -> MeshSource<'a, Timeline<T>, S> {
        match self.warp {
            Some(w) => MeshSource::Exact(w),
            None => MeshSource::Strips {
                camera: self.camera,
                t_frame: self.t_frame,
                table: self.table,
            },
        }
    }
}

/// Extends the 32-bit µs timer to a monotonic [`Instant`], accepting readings a little
/// (< 2³¹ µs) older than the newest one without taking them for a wrap.
#[derive(Debug, Clone, Copy, Default)]
struct Clock {
    /// (low 32 bits, extended µs) of the newest reading.
    newest: Option<(u32, i64)>,
    wraps: u32,
}

impl Clock {
    /// The reading's instant and whether it wrapped the timer.
    fn extend(&mut self, now: u32) -> (Instant, bool) {
        let Some((low, ext)) = self.newest else {
            self.newest = Some((now, now as i64));
            return (Instant::from_micros(now as i64), false);
        };
        let d = now.wrapping_sub(low) as i32 as i64;
        let t = ext + d;
        let mut wrapped = false;
        if d > 0 {
            wrapped = now < low;
            self.wraps = self.wraps.saturating_add(u32::from(wrapped));
            self.newest = Some((now, t));
        }
        (Instant::from_micros(t), wrapped)
    }
}

/// Why a frame's table was not built.
#[derive(Debug, Clone, Copy)]
enum BuildError {
    Warp(WarpError),
    Smoother(SmootherError),
}

#[derive(Debug, Clone, Copy)]
struct Pending {
    frame: u32,
    t: Instant,
}

/// The pipeline with a timeline of `T` orientations and `S` strips per frame, fusing with
/// the filter `F`: [`AnyFilter`] (chosen at run time by [`StabilizerConfig::filter`],
/// [`Stabilizer::new`]) or one filter type ([`Stabilizer::with_filter`]), which links
/// only that filter's code — what a flash-limited board wants.
///
/// Memory: everything is inline (`size_of::<Stabilizer<320, 32>>()`: the timeline, two
/// strip tables — the current and the identity —, the filter with its strapdown twin,
/// and the virtual camera with its crop samples; the test
/// `memory_of_a_board_configuration` states the number).
#[derive(Debug, Clone)]
pub struct Stabilizer<const T: usize, const S: usize, F = AnyFilter> {
    cfg: StabilizerConfig,
    camera: Camera,
    motion: CameraMotion<F>,
    /// The inverse of the gyro's low-pass (`gyro_lowpass`), applied after the calibration.
    lowpass: LowpassInverse,
    timeline: Timeline<T>,
    clock: Clock,
    last_sample: Option<Instant>,
    stalled: bool,
    last_vsync: Option<Instant>,
    frames: u32,
    pending: Option<Pending>,
    virtual_camera: Virtual,
    table: StripTable<S>,
    /// Frame number of the table in `table` when it is good.
    good_frame: Option<u32>,
    identity: StripTable<S>,
    done: Option<(u32, Instant, WarpSource)>,
    faults: Faults,
}

/// The virtual camera's state.
#[derive(Debug, Clone)]
#[allow(clippy::large_enum_variant)] // one per Stabilizer, inline by design (no allocator)
enum Virtual {
    /// Locked, once the first frame has been built.
    Lock(Option<Quat>),
    Bell(Bell),
}

impl<const T: usize, const S: usize> Stabilizer<T, S> {
    /// A stabilizer for `camera` with the filter `cfg.filter` (rest bias per
    /// `cfg.rest_bias`); an error when `S` strips do not fit the image (0 or more than
    /// its height) or the virtual camera's parameters are out of range.
    pub fn new(cfg: StabilizerConfig, camera: Camera) -> Result<Self, ConfigError> {
        Self::with_filter(cfg, camera, AnyFilter::new(cfg.filter, cfg.rest_bias))
    }
}

impl<const T: usize, const S: usize, F: OrientationFilter> Stabilizer<T, S, F> {
    /// A stabilizer for `camera` fusing with `filter` (`cfg.filter` and `cfg.rest_bias`
    /// are not used; the filter's gaps follow [`FusionParams::default`]); errors as
    /// [`Stabilizer::new`].
    pub fn with_filter(
        cfg: StabilizerConfig,
        camera: Camera,
        filter: F,
    ) -> Result<Self, ConfigError> {
        let fixed = FnSource(|_| Ok::<Quat, TimelineError>(Quat::IDENTITY));
        let identity = StripTable::build(&FrameWarp::new(
            &camera,
            Instant::ZERO,
            Quat::IDENTITY,
            &fixed,
        ))
        .map_err(ConfigError::Strips)?;
        let virtual_camera = match cfg.virtual_camera {
            VirtualCamera::Lock => Virtual::Lock(None),
            VirtualCamera::Bell(p) => {
                Virtual::Bell(Bell::new(&camera, &p).map_err(ConfigError::Smoother)?)
            }
        };
        Ok(Self {
            cfg,
            camera,
            motion: CameraMotion::new(filter, FusionParams::default()),
            lowpass: cfg.calibration.lowpass(),
            timeline: Timeline::new(cfg.time_map),
            clock: Clock::default(),
            last_sample: None,
            stalled: false,
            last_vsync: None,
            frames: 0,
            pending: None,
            virtual_camera,
            table: identity.clone(),
            good_frame: None,
            identity,
            done: None,
            faults: Faults::default(),
        })
    }

    /// The camera the tables are built for.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// The fault counters.
    pub fn faults(&self) -> &Faults {
        &self.faults
    }

    /// The filter's current attitude estimate (gravity-aligned).
    pub fn orientation(&self) -> Quat {
        self.motion.attitude()
    }

    /// The camera's motion (strapdown of the bias-corrected gyro): the frame of the
    /// timeline and of the virtual camera.
    pub fn motion(&self) -> Quat {
        self.motion.motion()
    }

    /// The timeline.
    pub fn timeline(&self) -> &Timeline<T> {
        &self.timeline
    }

    /// The virtual camera's orientation of the last built frame, in the motion's frame
    /// (None before the first).
    pub fn virtual_orientation(&self) -> Option<Quat> {
        match &self.virtual_camera {
            Virtual::Lock(q) => *q,
            Virtual::Bell(b) => b.virtual_orientation(),
        }
    }

    /// Takes one IMU input.
    pub fn push_imu(&mut self, input: ImuInput) {
        match input {
            ImuInput::BusError => {
                self.faults.bus_errors = self.faults.bus_errors.saturating_add(1);
                warn!("IMU bus error ({} so far)", self.faults.bus_errors);
            }
            ImuInput::FifoOverflow => {
                self.faults.fifo_overflows = self.faults.fifo_overflows.saturating_add(1);
                warn!("IMU FIFO overflow ({} so far)", self.faults.fifo_overflows);
            }
            ImuInput::Sample(r) => self.push_sample(r),
        }
    }

    fn push_sample(&mut self, r: RawReading) {
        let t = self.extend(r.timer_us);
        let raw = RawSample {
            t,
            gyro: r.gyro,
            accel: r.accel,
            gyro_range: self.cfg.gyro_range,
            accel_range: self.cfg.accel_range,
        };
        let s = self
            .lowpass
            .apply(&self.cfg.calibration.apply(&raw.scaled()));
        if self.motion.update(&s).is_err() {
            self.faults.rejected_samples = self.faults.rejected_samples.saturating_add(1);
            warn!("IMU sample rejected (time not increasing)");
            return;
        }
        if self.timeline.push(t, self.motion.motion()).is_err() {
            self.faults.timeline_errors = self.faults.timeline_errors.saturating_add(1);
        }
        if self.stalled {
            info!("IMU samples again");
            self.stalled = false;
        }
        self.last_sample = Some(t);
    }

    fn extend(&mut self, timer_us: u32) -> Instant {
        let (t, wrapped) = self.clock.extend(timer_us);
        if wrapped {
            self.faults.timer_wraps = self.clock.wraps;
            info!("us timer wrapped ({} wraps)", self.clock.wraps);
        }
        t
    }

    /// A frame started (VSYNC) at the timer reading `timer_us`. A frame still waiting
    /// for its orientations is answered with the fallback first (see [`Self::take_output`]).
    pub fn frame_start(&mut self, timer_us: u32) {
        let t = self.extend(timer_us);
        if let Some(prev) = self.last_vsync {
            let p = self.cfg.frame_period_us as i64 * 1000;
            let dt = (t - prev).nanos();
            if p > 0 && 2 * dt > 3 * p {
                let lost = ((dt + p / 2) / p - 1).clamp(0, u32::MAX as i64) as u32;
                self.faults.missing_vsync = self.faults.missing_vsync.saturating_add(lost);
                warn!("{} VSYNC missing before frame {}", lost, self.frames);
            }
        }
        self.last_vsync = Some(t);
        if let Some(p) = self.pending.take() {
            self.faults.superseded_frames = self.faults.superseded_frames.saturating_add(1);
            warn!("frame {} superseded before its table was built", p.frame);
            self.fallback(p);
        }
        self.pending = Some(Pending {
            frame: self.frames,
            t,
        });
        self.frames = self.frames.wrapping_add(1);
    }

    /// Drains both queues (IMU inputs first: they may complete the waiting frame).
    pub fn drain(&mut self, imu: &mut Consumer<'_, ImuInput>, vsync: &mut Consumer<'_, u32>) {
        while let Some(i) = imu.dequeue() {
            self.push_imu(i);
        }
        while let Some(v) = vsync.dequeue() {
            // Samples that arrive meanwhile complete the previous frame first.
            while let Some(i) = imu.dequeue() {
                self.push_imu(i);
            }
            self.frame_start(v);
        }
    }

    /// Main-loop step at timer reading `now_us`: builds the waiting frame's table when
    /// the timeline covers it, or answers it with the fallback when the IMU has stalled.
    /// A frame whose first lookups are older than the timeline's oldest entry (the IMU
    /// began after them, or they left the ring) gets the fallback too, counted as a warp
    /// error.
    /// Returns the frame finished by this call, if any.
    pub fn service(&mut self, now_us: u32) -> Option<FrameOutput<'_, T, S>> {
        let p = self.pending?;
        let (start, end) = self.camera.lookup_span(p.t);
        let map = self.timeline.time_map();
        if let Some((oldest, _)) = self
            .timeline
            .span()
            .filter(|&(_, newest)| newest >= map.imu_time(end))
        {
            self.pending = None;
            // The timeline reached the end of the frame's lookups; their start must still
            // be held too. It is not when the IMU began (or came back after a gap) after
            // the frame's first lookups: rows inside the frame may then be covered, so the
            // strips would build, but not the mesh margin's rows, and the exact mesh of a
            // fresh frame would fail half streamed. Such a frame gets the fallback, before
            // the virtual camera steps.
            self.build(p, oldest <= map.imu_time(start));
            return self.take_output();
        }
        let now = self.clock_peek(now_us);
        let since = self.last_sample.unwrap_or(p.t).max(p.t);
        let timeout = Duration::from_micros(self.cfg.stall_timeout_us as i64);
        if now - since > timeout {
            if !self.stalled {
                self.stalled = true;
                self.faults.imu_stalls = self.faults.imu_stalls.saturating_add(1);
                warn!(
                    "IMU stalled: no sample for more than {} us",
                    self.cfg.stall_timeout_us
                );
            }
            self.pending = None;
            self.fallback(p);
            return self.take_output();
        }
        None
    }

    /// The instant of a timer reading without moving the clock.
    fn clock_peek(&self, now_us: u32) -> Instant {
        let mut c = self.clock;
        c.extend(now_us).0
    }

    /// The virtual orientation of frame `p` (the smoother steps here, once per frame).
    fn virtual_orientation_for(&mut self, p: Pending) -> Result<Quat, BuildError> {
        match &mut self.virtual_camera {
            Virtual::Lock(Some(q)) => Ok(*q),
            Virtual::Lock(held) => {
                let (a, b) = self.camera.readout_span(p.t);
                let mid = a + Duration::from_nanos((b - a).nanos() / 2);
                let q = self
                    .timeline
                    .orientation_at(mid)
                    .map_err(|e| BuildError::Warp(WarpError::Orientation(e)))?;
                *held = Some(q);
                Ok(q)
            }
            Virtual::Bell(bell) => {
                // Gravity, as the filter sees it now, in the motion's frame.
                self.timeline.set_up(self.motion.up());
                let out = bell
                    .update(&self.camera, p.t, &self.timeline)
                    .map_err(BuildError::Smoother)?;
                if out.status == CropStatus::Infeasible {
                    self.faults.crop_infeasible = self.faults.crop_infeasible.saturating_add(1);
                    warn!(
                        "frame {}: the crop does not fit even the physical view (overshoot {} px/65536)",
                        p.frame, out.overshoot
                    );
                }
                Ok(out.orientation)
            }
        }
    }

    /// Builds frame `p`'s table, or answers it with the fallback; `start_held`: the
    /// timeline holds the first instant its warp looks up ([`Camera::lookup_span`]).
    fn build(&mut self, p: Pending, start_held: bool) {
        let held = if start_held {
            Ok(())
        } else {
            Err(BuildError::Warp(WarpError::Orientation(
                TimelineError::TooOld,
            )))
        };
        let built = held
            .and_then(|()| self.virtual_orientation_for(p))
            .and_then(|qv| {
                StripTable::build(&FrameWarp::new(&self.camera, p.t, qv, &self.timeline))
                    .map_err(BuildError::Warp)
            });
        match built {
            Ok(table) => {
                self.table = table;
                self.good_frame = Some(p.frame);
                self.done = Some((p.frame, p.t, WarpSource::Fresh));
            }
            Err(BuildError::Warp(e)) => {
                self.faults.warp_errors = self.faults.warp_errors.saturating_add(1);
                warn!("frame {}: warp failed: {}", p.frame, e);
                self.fallback(p);
            }
            Err(BuildError::Smoother(e)) => {
                self.faults.smoother_errors = self.faults.smoother_errors.saturating_add(1);
                warn!("frame {}: virtual camera held: {}", p.frame, e);
                self.fallback(p);
            }
        }
    }

    fn fallback(&mut self, p: Pending) {
        self.faults.fallbacks = self.faults.fallbacks.saturating_add(1);
        let recent = self
            .good_frame
            .is_some_and(|g| p.frame.wrapping_sub(g) <= self.cfg.hold_frames);
        let source = if recent {
            WarpSource::LastGood
        } else {
            self.good_frame = None;
            WarpSource::Identity
        };
        self.done = Some((p.frame, p.t, source));
    }

    /// The most recently finished frame (fresh or fallback), once; None if none since
    /// the last call.
    pub fn take_output(&mut self) -> Option<FrameOutput<'_, T, S>> {
        let (frame, t_frame, source) = self.done.take()?;
        let table = match source {
            WarpSource::Fresh | WarpSource::LastGood => &self.table,
            WarpSource::Identity => &self.identity,
        };
        // A fresh frame's virtual orientation is the virtual camera's (it stepped for this
        // frame), and right after the build the timeline still covers the frame's lookups
        // (it is pushed to only by `drain`, which the borrow of the output keeps out).
        let warp = self
            .virtual_orientation()
            .filter(|_| source == WarpSource::Fresh)
            .map(|qv| FrameWarp::new(&self.camera, t_frame, qv, &self.timeline));
        Some(FrameOutput {
            frame,
            t_frame,
            source,
            table,
            warp,
            camera: &self.camera,
        })
    }
}

#[cfg(test)]
mod tests {
    extern crate std;

    use super::*;
    use crate::camera::CameraConfig;
    use crate::warp::Strip;
    use heapless::spsc::Queue;

    const PERIOD_US: u32 = 1000;
    const FRAME_US: u32 = 33_333;

    fn camera() -> Camera {
        let mut c = CameraConfig::pinhole(640, 480, 500.0, 500.0, 319.5, 239.5);
        c.readout_time = 0.01;
        Camera::new(&c).unwrap()
    }

    fn stabilizer() -> Stabilizer<128, 8> {
        let cfg = StabilizerConfig {
            gyro_range: GyroRange::Dps250,
            accel_range: AccelRange::G4,
            frame_period_us: FRAME_US,
            ..StabilizerConfig::default()
        };
        Stabilizer::new(cfg, camera()).unwrap()
    }

    /// At rest, level, turning slowly about camera z: 8192 counts = 1 g at ±4 g; 131
    /// counts ≈ 1 °/s at ±250 °/s.
    fn reading(timer_us: u32) -> RawReading {
        RawReading {
            timer_us,
            gyro: [0, 0, 131],
            accel: [0, -8192, 0],
        }
    }

    /// Feeds samples from `t0` for `n` periods, a VSYNC every FRAME_US, and services
    /// after each sample; returns the sources of the finished frames.
    fn run(
        s: &mut Stabilizer<128, 8>,
        t0: u32,
        n: u32,
        skip_vsync: Option<u32>,
    ) -> heapless::Vec<WarpSource, 64> {
        let mut out = heapless::Vec::new();
        let mut next_vsync = t0 + 5_000;
        let mut k_vsync = 0;
        for k in 0..n {
            let t = t0.wrapping_add(k * PERIOD_US);
            s.push_imu(ImuInput::Sample(reading(t)));
            if t.wrapping_sub(next_vsync) as i32 >= 0 {
                if skip_vsync != Some(k_vsync) {
                    s.frame_start(next_vsync);
                }
                k_vsync += 1;
                next_vsync = next_vsync.wrapping_add(FRAME_US);
            }
            if let Some(f) = s.service(t) {
                // Only a fresh frame sends exact vertices; a fallback sends its strips.
                assert_eq!(f.warp.is_some(), f.source == WarpSource::Fresh);
                let _ = out.push(f.source);
            }
        }
        out
    }

    #[test]
    fn frames_get_fresh_tables_through_the_queues() {
        let mut imu: Queue<ImuInput, 64> = Queue::new();
        let mut vs: Queue<u32, 4> = Queue::new();
        let (mut ip, mut ic) = imu.split();
        let (mut vp, mut vc) = vs.split();
        let mut s = stabilizer();
        let mut fresh = 0;
        for k in 0..300u32 {
            let t = 1_000_000 + k * PERIOD_US;
            ip.enqueue(ImuInput::Sample(reading(t))).unwrap();
            if k % 33 == 5 {
                vp.enqueue(t).unwrap();
            }
            s.drain(&mut ic, &mut vc);
            let mut built = None;
            if let Some(f) = s.service(t) {
                assert_eq!(f.source, WarpSource::Fresh);
                assert_eq!(f.table.strips().len(), 8);
                // The exact mesh's problem is the frame's: its instant and its virtual
                // orientation, on the timeline that covers it (every vertex solves).
                let w = f.warp.unwrap();
                assert_eq!(w.t_frame, f.t_frame);
                let streamed = stream_gwmt(f.mesh(), f.frame, 64, |_: &[u8]| Ok::<(), ()>(()));
                assert!(streamed.is_ok(), "{streamed:?}");
                built = Some(w.virtual_orientation);
                fresh += 1;
            }
            if let Some(qv) = built {
                assert_eq!(Some(qv), s.virtual_orientation());
            }
        }
        assert!(fresh >= 8, "{fresh}");
        assert_eq!(*s.faults(), Faults::default());
        assert!(s.virtual_orientation().is_some());
    }

    #[test]
    fn spi_errors_and_fifo_overflows_are_counted_and_frames_continue() {
        let mut s = stabilizer();
        s.push_imu(ImuInput::BusError);
        s.push_imu(ImuInput::BusError);
        s.push_imu(ImuInput::FifoOverflow);
        let out = run(&mut s, 1_000_000, 200, None);
        assert_eq!(s.faults().bus_errors, 2);
        assert_eq!(s.faults().fifo_overflows, 1);
        assert!(!out.is_empty() && out.iter().all(|&x| x == WarpSource::Fresh));
    }

    #[test]
    fn stalled_imu_falls_back_to_last_good_then_identity() {
        let mut s = stabilizer();
        let out = run(&mut s, 1_000_000, 200, None);
        assert!(out.iter().all(|&x| x == WarpSource::Fresh));
        // The IMU stops; VSYNCs continue.
        let mut t = 1_000_000 + 200 * PERIOD_US;
        let mut sources = heapless::Vec::<WarpSource, 16>::new();
        for _ in 0..6 {
            t += FRAME_US;
            s.frame_start(t);
            if let Some(f) = s.service(t + 25_000) {
                sources.push(f.source).unwrap();
            }
        }
        assert_eq!(s.faults().imu_stalls, 1);
        assert_eq!(sources.len(), 6);
        assert_eq!(sources[0], WarpSource::LastGood);
        assert_eq!(*sources.last().unwrap(), WarpSource::Identity);
        // The IMU comes back: fresh tables again.
        let out = run(&mut s, t + 1000, 200, None);
        assert_eq!(*out.last().unwrap(), WarpSource::Fresh);
    }

    #[test]
    fn no_imu_at_all_gives_the_identity() {
        let mut s = stabilizer();
        s.frame_start(1000);
        let f = s.service(100_000).unwrap();
        assert_eq!(f.source, WarpSource::Identity);
        for st in f.table.strips() {
            let h = st.homography.to_f64();
            for (i, row) in h.iter().enumerate() {
                for (j, &x) in row.iter().enumerate() {
                    let want = if i == j { 1.0 } else { 0.0 };
                    assert!((x - want).abs() < 1e-6, "{h:?}");
                }
            }
        }
        assert_eq!(s.faults().imu_stalls, 1);
    }

    /// The IMU's first sample comes 0.5 ms before the first VSYNC of a camera read bottom
    /// to top: the frame's rows are covered (its strips build), but the 64-px mesh's last
    /// vertex row, y = 512 (32 rows below the image), is read 0.69 ms before row 479 and
    /// is not. The frame gets the fallback — a fresh table would fail half streamed — and
    /// the next frame is fresh and streams whole.
    #[test]
    fn a_frame_whose_lookups_began_before_the_imu_gets_the_fallback() {
        let mut c = CameraConfig::pinhole(640, 480, 500.0, 500.0, 319.5, 239.5);
        c.readout_time = 0.01;
        c.direction = crate::camera::ReadoutDirection::BottomToTop;
        let cfg = StabilizerConfig {
            gyro_range: GyroRange::Dps250,
            accel_range: AccelRange::G4,
            frame_period_us: FRAME_US,
            ..StabilizerConfig::default()
        };
        let mut s: Stabilizer<128, 8> = Stabilizer::new(cfg, Camera::new(&c).unwrap()).unwrap();
        let t_v = 1_000_000;
        let mut outputs = std::vec::Vec::new();
        for k in 0..80u32 {
            let t = t_v - 500 + k * PERIOD_US;
            s.push_imu(ImuInput::Sample(reading(t)));
            if k == 1 || k == 35 {
                s.frame_start(t_v + (k / 34) * FRAME_US);
            }
            if let Some(f) = s.service(t) {
                let streamed = stream_gwmt(f.mesh(), f.frame, 64, |_: &[u8]| Ok::<(), ()>(()));
                outputs.push((f.frame, f.source, streamed.is_ok()));
            }
        }
        assert_eq!(
            outputs,
            [
                (0, WarpSource::Identity, true),
                (1, WarpSource::Fresh, true)
            ]
        );
        assert_eq!(s.faults().warp_errors, 1);
        assert_eq!(s.faults().fallbacks, 1);
    }

    #[test]
    fn missing_vsync_is_counted() {
        let mut s = stabilizer();
        let out = run(&mut s, 1_000_000, 300, Some(3));
        assert_eq!(s.faults().missing_vsync, 1);
        assert!(out.iter().all(|&x| x == WarpSource::Fresh));
    }

    #[test]
    fn timer_wrap_is_counted_and_time_stays_monotonic() {
        let mut s = stabilizer();
        let out = run(&mut s, u32::MAX - 150_000, 300, None);
        assert_eq!(s.faults().timer_wraps, 1);
        assert_eq!(s.faults().rejected_samples, 0);
        assert!(out.len() >= 7 && out.iter().all(|&x| x == WarpSource::Fresh));
    }

    #[test]
    fn a_vsync_stamp_older_than_the_newest_sample_is_not_a_wrap() {
        let mut c = Clock::default();
        let a = u32::MAX - 1000;
        assert_eq!(c.extend(a).0, Instant::from_micros(a as i64));
        assert_eq!(c.extend(a + 500).0, Instant::from_micros(a as i64 + 500));
        // An older stamp (the VSYNC interrupt lost the race): earlier, not a wrap.
        let (t, w) = c.extend(a + 200);
        assert!(!w && t == Instant::from_micros(a as i64 + 200));
        assert_eq!(c.wraps, 0);
        let (t, w) = c.extend(10);
        assert!(w && t == Instant::from_micros(u32::MAX as i64 + 11));
        assert_eq!(c.wraps, 1);
    }

    #[test]
    fn one_filter_type_gives_the_same_results_as_its_run_time_choice() {
        use crate::fusion::{FusionParams, Mahony, MahonyParams, RestParams};
        let mut any = stabilizer();
        let cfg = StabilizerConfig {
            gyro_range: GyroRange::Dps250,
            accel_range: AccelRange::G4,
            frame_period_us: FRAME_US,
            ..StabilizerConfig::default()
        };
        // What AnyFilter::new(Mahony, rest_bias = true) builds, as its own type.
        let params = FusionParams {
            rest: Some(RestParams::default()),
            ..FusionParams::default()
        };
        let mahony = Mahony::new(params, MahonyParams::default().into());
        let mut one: Stabilizer<128, 8, Mahony> =
            Stabilizer::with_filter(cfg, camera(), mahony).unwrap();
        let mut frames = 0;
        for k in 0..300u32 {
            let t = 1_000_000 + k * PERIOD_US;
            // Turning at a varying rate, so that the orientations differ frame to frame.
            let r = RawReading {
                gyro: [(k % 50) as i16 * 20, 131, -((k % 30) as i16) * 10],
                ..reading(t)
            };
            any.push_imu(ImuInput::Sample(r));
            one.push_imu(ImuInput::Sample(r));
            if k % 33 == 5 {
                any.frame_start(t);
                one.frame_start(t);
            }
            assert_eq!(any.orientation().to_bits(), one.orientation().to_bits());
            let a = any
                .service(t)
                .map(|f| (f.source, f.table.strips()[3].rotation));
            let b = one
                .service(t)
                .map(|f| (f.source, f.table.strips()[3].rotation));
            assert_eq!(a, b, "sample {k}");
            frames += usize::from(a.is_some());
        }
        assert!(frames >= 8, "{frames}");
        assert_ne!(any.orientation(), Quat::IDENTITY);
    }

    #[test]
    fn superseded_frame_gets_a_fallback() {
        let mut s = stabilizer();
        let _ = run(&mut s, 1_000_000, 200, None);
        // Two VSYNCs before the IMU reaches the end of the first frame's readout.
        let t = 1_000_000 + 200 * PERIOD_US;
        s.frame_start(t);
        s.frame_start(t + 1000);
        assert_eq!(s.faults().superseded_frames, 1);
        assert_eq!(s.take_output().unwrap().source, WarpSource::LastGood);
    }

    /// The rotation angle between two orientations, rad.
    fn angle(a: Quat, b: Quat) -> f64 {
        let d = a.conj().mul(b).to_f64();
        2.0 * (d[1] * d[1] + d[2] * d[2] + d[3] * d[3])
            .sqrt()
            .atan2(d[0].abs())
    }

    /// Feeds `n` samples (1 kHz from 1 s, VSYNC every FRAME_US) whose first reads
    /// `first` and the others `rest`, and collects every finished frame's strip-3 table
    /// entry.
    fn frames(
        s: &mut Stabilizer<128, 8>,
        n: u32,
        first: RawReading,
        rest: RawReading,
    ) -> heapless::Vec<Strip, 128> {
        let mut out = heapless::Vec::new();
        for k in 0..n {
            let t = 1_000_000 + k * PERIOD_US;
            let r = if k == 0 { first } else { rest };
            s.push_imu(ImuInput::Sample(RawReading { timer_us: t, ..r }));
            if k % 33 == 5 {
                s.frame_start(t);
            }
            if let Some(f) = s.service(t) {
                assert_eq!(f.source, WarpSource::Fresh);
                let _ = out.push(f.table.strips()[3]);
            }
        }
        out
    }

    /// A camera at rest whose first accelerometer sample was level and whose later ones
    /// read a 2° tilt (a disturbed start): Mahony turns its attitude toward the tilt, but
    /// the camera did not move, so neither does the image: every frame's table is the
    /// same, bit for bit.
    #[test]
    fn gravity_corrections_do_not_move_the_image() {
        let mut s = stabilizer();
        let level = RawReading {
            timer_us: 0,
            gyro: [0; 3],
            accel: [0, -8192, 0],
        };
        // Tilted by 2° about camera x: a = g [0, −cos 2°, −sin 2°], in counts at ±4 g.
        let tilted = RawReading {
            accel: [0, -8187, -286],
            ..level
        };
        // The state after the first (level) sample: attitude and motion start equal.
        let start = {
            let mut c = stabilizer();
            c.push_imu(ImuInput::Sample(RawReading {
                timer_us: 1_000_000,
                ..level
            }));
            assert_eq!(c.motion(), c.orientation());
            c.motion()
        };
        let tables = frames(&mut s, 2000, level, tilted);
        assert!(tables.len() >= 50, "{}", tables.len());
        let same = |a: &Strip, b: &Strip| a.rotation == b.rotation && a.homography == b.homography;
        assert!(
            tables.iter().all(|t| same(t, &tables[0])),
            "the image moved"
        );
        // The filter did correct: its attitude turned toward the tilt.
        let turned = angle(start, s.orientation()).to_degrees();
        assert!(turned > 0.5 && turned < 2.1, "attitude turned {turned}°");
        // The motion did not turn (to the renormalisation's unit of the last bit).
        assert!(angle(start, s.motion()) < 1e-8, "the motion turned");
        // … and told the timeline where up is now.
        let up = s.timeline().up().to_f64();
        assert!((up[2].acos().to_degrees() - turned).abs() < 0.05, "{up:?}");
    }

    /// A 30 °/s turn for 2 s (60°, far beyond the 10 % crop's ~7°): Bell's filter
    /// follows it and keeps the crop inside the frame; the lock stays where it was.
    #[test]
    fn the_virtual_camera_follows_a_turn_and_the_lock_does_not() {
        let turn = RawReading {
            timer_us: 0,
            gyro: [0, 3930, 0],
            accel: [0, -8192, 0],
        };
        let mut bell = stabilizer();
        let _ = frames(&mut bell, 2000, turn, turn);
        let lag = angle(bell.virtual_orientation().unwrap(), bell.motion()).to_degrees();
        assert!(lag < 7.5, "Bell lags the camera by {lag}°");
        assert_eq!(bell.faults().crop_infeasible, 0);
        assert_eq!(bell.faults().smoother_errors, 0);
        let mut lock = Stabilizer::<128, 8>::new(
            StabilizerConfig {
                virtual_camera: VirtualCamera::Lock,
                ..bell.cfg
            },
            camera(),
        )
        .unwrap();
        let _ = frames(&mut lock, 2000, turn, turn);
        let held = angle(lock.virtual_orientation().unwrap(), lock.motion()).to_degrees();
        assert!(
            (held - 59.0).abs() < 2.0,
            "the lock is {held}° from the camera"
        );
    }

    #[test]
    fn bad_virtual_camera_parameters_are_an_error() {
        let p = BellParams {
            search_steps: 0,
            ..BellParams::default()
        };
        let cfg = StabilizerConfig {
            virtual_camera: VirtualCamera::Bell(p),
            ..StabilizerConfig::default()
        };
        assert_eq!(
            Stabilizer::<128, 8>::new(cfg, camera()).err(),
            Some(ConfigError::Smoother(SmootherError::BadParameter))
        );
        assert_eq!(
            Stabilizer::<128, 0>::new(StabilizerConfig::default(), camera()).err(),
            Some(ConfigError::Strips(WarpError::StripCount))
        );
    }

    /// The RAM of the board's configuration (40 ms of timeline at 8 kHz, 32 strips,
    /// Mahony): the issue's budget is 16 KiB for the core.
    #[test]
    fn memory_of_a_board_configuration() {
        use crate::fusion::Mahony;
        let n = core::mem::size_of::<Stabilizer<320, 32, Mahony>>();
        std::println!("Stabilizer<320, 32, Mahony>: {n} B");
        assert!(n <= 16 * 1024, "{n} B");
    }
}
