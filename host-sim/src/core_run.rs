//! Drives the fixed-point core (`gyrowarp_core`) over a dataset on the host: the same
//! code that runs on the drone, fed from the recording instead of the SPI bus.

use anyhow::{bail, Context};
use gyrowarp_core::fusion::{
    AnyFilter, CameraMotion, FilterKind, FixedRateError, FixedRateMahony, FusionParams,
    MahonyParams, OrientationFilter, Update,
};
use gyrowarp_core::imu::{Calibration, CalibrationConfig, ImuAxes, ImuSample, LowpassInverse};
use gyrowarp_core::time::{Duration, Instant};
use gyrowarp_core::timeline::{TimeMap, Timeline};
use indicatif::ProgressBar;

use crate::dataset::{CameraModel, FrameRecord, ImuRecord};
use crate::reference::fusion::FixedRateMahonyFilter;

/// The core's calibration and clock map from a camera model.
pub fn core_calibration(cam: &CameraModel) -> anyhow::Result<(Calibration, TimeMap)> {
    let imu_axes = match cam.imu_axes.as_deref() {
        Some(s) => ImuAxes::parse(s).with_context(|| format!("imu_axes = {s:?}"))?,
        None => ImuAxes::IDENTITY,
    };
    let cfg = CalibrationConfig {
        gyro_bias: cam.gyro_bias.unwrap_or([0.0; 3]),
        gyro_scale: cam.gyro_scale.unwrap_or([0.0; 3]),
        gyro_cross_axis: cam.gyro_cross_axis.unwrap_or([0.0; 3]),
        g_sensitivity: cam.g_sensitivity.unwrap_or([0.0; 3]),
        imu_axes,
        imu_rotation: cam.imu_rotation.unwrap_or([0.0; 3]),
        gyro_lowpass: cam.gyro_lowpass.unwrap_or(0.0),
    };
    let cal = Calibration::new(&cfg).context("the calibration cannot be applied")?;
    let map = TimeMap::from_f64(
        cam.time_offset.unwrap_or(0.0),
        cam.clock_drift.unwrap_or(0.0),
    );
    Ok((cal, map))
}

/// An IMU record as the core's sample (rounded and saturated into its Q formats).
pub fn core_sample(rec: &ImuRecord) -> ImuSample {
    ImuSample::from_f64(rec.t, rec.gyro, rec.accel, None)
}

/// A record through the core's calibration and then its inverse of the gyro's low-pass
/// (`lp`, from [`Calibration::lowpass`], fed the records in time order).
pub fn calibrated(cal: &Calibration, lp: &mut LowpassInverse, rec: &ImuRecord) -> ImuSample {
    lp.apply(&cal.apply(&core_sample(rec)))
}

/// Which of the core's two orientations a run records.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Track {
    /// The filter's attitude (gravity-aligned): what `compare` checks.
    Attitude,
    /// The camera's motion (the strapdown of the bias-corrected gyro,
    /// [`CameraMotion::motion`]): what the warp and the smoother take.
    Motion,
}

/// The orientations the core computed, one per accepted sample.
#[derive(Debug, Clone, Default)]
pub struct CoreRun {
    /// (t_imu in s, q = R_wc as [w, x, y, z]) per accepted sample, the first included,
    /// of the [`Track`] asked for.
    pub orientations: Vec<(f64, [f64; 4])>,
    /// With [`Track::Motion`], the fusion's up direction in the motion's frame at the
    /// same instants ([`CameraMotion::up`]: what the horizon lock levels against);
    /// empty with [`Track::Attitude`].
    pub up: Vec<[f64; 3]>,
    /// Samples the filter rejected (time not increasing).
    pub rejected: usize,
    /// Gaps the filter held through.
    pub gaps: usize,
}

/// The core's filter of `kind` (default parameters, `rest_bias` on or off) with the
/// strapdown of its bias-corrected gyro beside it, as the firmware's Stabilizer runs it.
pub fn camera_motion(kind: FilterKind, rest_bias: bool) -> CameraMotion<AnyFilter> {
    CameraMotion::new(AnyFilter::new(kind, rest_bias), FusionParams::default())
}

/// Runs the core's filter of `kind` over a whole log, recording `track` (IMU axes, IMU clock).
pub fn run_core(
    imu: &[ImuRecord],
    cal: &Calibration,
    kind: FilterKind,
    rest_bias: bool,
    track: Track,
    progress: &ProgressBar,
) -> CoreRun {
    let mut f = camera_motion(kind, rest_bias);
    let mut lp = cal.lowpass();
    let mut run = CoreRun {
        orientations: Vec::with_capacity(imu.len()),
        ..CoreRun::default()
    };
    for (i, rec) in imu.iter().enumerate() {
        match f.update(&calibrated(cal, &mut lp, rec)) {
            Ok(u) => {
                if u == Update::Gap {
                    run.gaps += 1;
                }
                let q = match track {
                    Track::Attitude => f.attitude(),
                    Track::Motion => {
                        run.up.push(f.up().to_f64());
                        f.motion()
                    }
                };
                run.orientations.push((rec.t, q.to_f64()));
            }
            Err(_) => run.rejected += 1,
        }
        if i % 4096 == 0 {
            progress.set_position(i as u64);
        }
    }
    progress.set_position(imu.len() as u64);
    run
}

/// Timeline capacity of the streaming replay: 512 entries hold 64 ms at 8 kHz.
const REPLAY_TIMELINE: usize = 512;

/// The core's orientation at every frame's row-0 instant, streaming as the firmware
/// does: samples go into a fixed-capacity [`Timeline`], and each frame is looked up as
/// soon as the IMU has passed its instant. Frames outside the IMU log are an error that
/// names the frame.
pub fn frame_orientations(
    imu: &[ImuRecord],
    frames: &[FrameRecord],
    cal: &Calibration,
    map: TimeMap,
    kind: FilterKind,
    rest_bias: bool,
    progress: &ProgressBar,
) -> anyhow::Result<Vec<(FrameRecord, [f64; 4])>> {
    let mut f = AnyFilter::new(kind, rest_bias);
    let mut lp = cal.lowpass();
    let mut tl: Timeline<REPLAY_TIMELINE> = Timeline::new(map);
    let mut out = Vec::with_capacity(frames.len());
    let mut next = 0usize;
    let first_imu = imu.first().map(|r| r.t).unwrap_or(0.0);
    for (i, rec) in imu.iter().enumerate() {
        if f.update(&calibrated(cal, &mut lp, rec)).is_err() {
            continue;
        }
        // A gap makes the held orientation a guess; the timeline keeps it, as the
        // firmware does, and the dataset reader has already warned about the gap.
        tl.push(Instant::from_secs_f64(rec.t), f.orientation()).ok();
        while let Some(fr) = frames.get(next) {
            let t_cam = Instant::from_secs_f64(fr.t);
            if map.imu_time(t_cam) > Instant::from_secs_f64(rec.t) {
                break;
            }
            let q = tl.orientation_at(t_cam).with_context(|| {
                format!(
                    "frame {} at t = {} s (IMU clock {:.6} s) is before the IMU log, which starts at {} s",
                    fr.frame,
                    fr.t,
                    map.imu_time(t_cam).as_secs_f64(),
                    first_imu
                )
            });
            out.push((*fr, q?.to_f64()));
            next += 1;
        }
        if i % 4096 == 0 {
            progress.set_position(i as u64);
        }
    }
    progress.set_position(imu.len() as u64);
    if let Some(fr) = frames.get(next) {
        bail!(
            "frame {} at t = {} s (camera clock) is after the end of the IMU log ({} s on the IMU clock); {} frames could not be replayed",
            fr.frame,
            fr.t,
            imu.last().map(|r| r.t).unwrap_or(0.0),
            frames.len() - next
        );
    }
    Ok(out)
}

/// The rotation angle between two orientations, rad: 2·atan2(|v|, |w|) of a* ⊗ b,
/// accurate for tiny angles where 2·acos(|a·b|) is not.
pub fn angle_between(a: [f64; 4], b: [f64; 4]) -> f64 {
    let [aw, ax, ay, az] = a;
    let [bw, bx, by, bz] = b;
    // a* ⊗ b
    let w = aw * bw + ax * bx + ay * by + az * bz;
    let x = aw * bx - ax * bw - ay * bz + az * by;
    let y = aw * by + ax * bz - ay * bw - az * bx;
    let z = aw * bz - ax * by + ay * bx - az * bw;
    2.0 * (x * x + y * y + z * z).sqrt().atan2(w.abs())
}

/// Maps the core's filter names to the core's enum.
pub fn core_kind(name: &str) -> Option<FilterKind> {
    FilterKind::from_name(name)
}

/// The core's fixed-rate Mahony and its f64 twin with the same gains (the twin's read
/// from the core's Q16.16 and Q25) and period (the core's Q32 seconds), so that the two
/// differ by the core's arithmetic alone.
pub fn fixed_rate_mahony_pair(
    p: MahonyParams,
    period: Duration,
    max_dt: Duration,
) -> Result<(FixedRateMahony, FixedRateMahonyFilter), FixedRateError> {
    let core = FixedRateMahony::new(p, period, max_dt)?;
    let dt = period.to_secs_q32().unwrap_or(0) as f64 / 2f64.powi(32);
    let twin = FixedRateMahonyFilter::new(
        crate::reference::MahonyParams {
            kp: p.kp.to_num(),
            ki: p.ki.to_num(),
            integral_limit: p.integral_limit.to_num(),
        },
        dt,
        max_dt.as_secs_f64(),
    );
    Ok((core, twin))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angle_between_small_rotations() {
        let h = 1e-7f64;
        let a = [1.0, 0.0, 0.0, 0.0];
        let b = [h.cos(), 0.0, h.sin(), 0.0];
        assert!((angle_between(a, b) - 2.0 * h).abs() < 1e-20);
        let nb = b.map(|v| -v);
        assert!((angle_between(a, nb) - 2.0 * h).abs() < 1e-20);
    }
}
