//! Issue 5's hard guarantee against any motion: the core's virtual camera (Bell's filter
//! at zero lookahead, or with a lookahead of 1–4 frames) never shows a pixel from outside
//! the frame unless not even the physical view can avoid it — for random cameras (size,
//! focal length, principal point, readout time and direction, radial distortion), crop
//! margins in (0, 0.45], horizon locks and motions from a still hand to fpv rates with
//! jerks.
//!
//! The check is independent of the core's own test: the f64 reference's exact per-row
//! warp (`RefCrop`, the metric's sampling: 65 rows × 17 columns, twice the smoother's
//! density, and no guard) evaluates each output orientation against the f64 orientations
//! the core's Q30 timeline was quantised from. A frame that does not fit must be one on
//! which the physical orientation does not fit either, and the core must have said so
//! (`CropStatus::Infeasible`).

use gyrowarp_core::camera::{Camera, CameraConfig, ReadoutDirection};
use gyrowarp_core::math::{Quat, Q30};
use gyrowarp_core::smoother::{BellParams, CropParams, CropStatus, HorizonLock, Lookahead};
use gyrowarp_core::time::Instant;
use gyrowarp_core::timeline::Timeline;
use gyrowarp_sim::reference::smoother::{RefCrop, RefCropParams};
use gyrowarp_sim::reference::warp::{ExactWarp, Readout, RefCamera, ROW_TIME_MARGIN};
use gyrowarp_sim::reference::ReferenceTimeline;
use gyrowarp_sim::reference::TimelineError;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use proptest::prelude::*;

/// IMU rate of the generated motion, Hz.
const RATE: f64 = 1000.0;
/// Frames per second.
const FPS: f64 = 30.0;
/// Frames per case.
const FRAMES: usize = 40;

/// One axis of the angular velocity: a constant turn plus two sinusoids (rad/s, Hz,
/// rad), and a jerk — a step of the rate at `t_step` — of `step` rad/s.
#[derive(Debug, Clone, Copy)]
struct AxisMotion {
    turn: f64,
    waves: [(f64, f64, f64); 2],
    step: f64,
    t_step: f64,
}

impl AxisMotion {
    fn rate(&self, t: f64) -> f64 {
        let tau = std::f64::consts::TAU;
        self.turn
            + self
                .waves
                .iter()
                .map(|&(a, f, ph)| a * (tau * f * t + ph).sin())
                .sum::<f64>()
            + if t >= self.t_step { self.step } else { 0.0 }
    }
}

/// A hand's drift, a drone's vibration, an fpv flip: the scale of every rate.
fn axis(scale: f64) -> impl Strategy<Value = AxisMotion> {
    (
        -1.0f64..1.0,
        prop::array::uniform2((-1.0f64..1.0, 0.2f64..25.0, 0.0f64..6.3)),
        prop_oneof![Just(0.0), -1.0f64..1.0],
        0.0f64..2.0,
    )
        .prop_map(move |(turn, waves, step, t_step)| AxisMotion {
            turn: turn * scale,
            waves: waves.map(|(a, f, ph)| (a * scale, f, ph)),
            step: step * scale,
            t_step,
        })
}

fn motion() -> impl Strategy<Value = [AxisMotion; 3]> {
    prop_oneof![Just(0.05), Just(0.5), Just(2.0), Just(8.0)]
        .prop_flat_map(|scale| prop::array::uniform3(axis(scale)))
}

/// Orientation samples at [`RATE`] from `t = 0` to `duration`: the exact exponential map
/// of the midpoint rate, R ← R exp(ω dt) (camera axes).
fn integrate(
    m: &[AxisMotion; 3],
    q0: UnitQuaternion<f64>,
    duration: f64,
) -> Vec<(f64, UnitQuaternion<f64>)> {
    let n = (duration * RATE).ceil() as usize;
    let mut q = q0;
    let mut out = Vec::with_capacity(n + 1);
    out.push((0.0, q));
    for i in 1..=n {
        let (t0, t1) = ((i - 1) as f64 / RATE, i as f64 / RATE);
        let tm = 0.5 * (t0 + t1);
        let w = Vector3::new(m[0].rate(tm), m[1].rate(tm), m[2].rate(tm));
        q *= UnitQuaternion::from_scaled_axis(w / RATE);
        out.push((t1, q));
    }
    out
}

#[derive(Debug, Clone)]
struct Case {
    cam: CameraConfig,
    margin: f64,
    horizon: usize,
    ahead: u16,
    start: [f64; 3],
    motion: [AxisMotion; 3],
}

fn case() -> impl Strategy<Value = Case> {
    (
        (160u32..=1920, 0.4f64..1.0),
        (prop_oneof![0.4f64..0.7, 0.7f64..2.0], 0.9f64..1.1),
        (-0.05f64..0.05, -0.05f64..0.05),
        prop_oneof![Just(0.0), 0.0f64..0.03],
        any::<bool>(),
        prop_oneof![
            Just([0.0, 0.0]),
            (-0.35f64..0.1, -0.05f64..0.05).prop_map(|(a, b)| [a, b])
        ],
        prop_oneof![0.02f64..=0.45, Just(0.1)],
        (0usize..3, prop_oneof![3 => Just(0u16), 1 => 1u16..=4]),
        prop::array::uniform3(-3.2f64..3.2),
        motion(),
    )
        .prop_map(
            |(
                (w, aspect),
                (f, fy),
                (dx, dy),
                readout,
                up,
                distortion,
                margin,
                (horizon, ahead),
                start,
                motion,
            )| {
                let h = ((w as f64 * aspect) as u32).max(90);
                let fx = f * w as f64;
                let mut cam = CameraConfig::pinhole(
                    w,
                    h,
                    fx,
                    fx * fy,
                    (0.5 + dx) * (w - 1) as f64,
                    (0.5 + dy) * (h - 1) as f64,
                );
                cam.readout_time = readout;
                cam.direction = if up {
                    ReadoutDirection::BottomToTop
                } else {
                    ReadoutDirection::TopToBottom
                };
                cam.distortion = distortion;
                Case {
                    cam,
                    margin,
                    horizon,
                    ahead,
                    start,
                    motion,
                }
            },
        )
}

/// Whether the reference's row-time iteration converges at every dense sample of the
/// frame: where the rolling shutter sweeps the image faster than the rows (a row map of
/// slope ≥ 1, seen at 8 rad/s with readouts above 16 ms) its fixed-point iteration does
/// not, and the check cannot judge the frame (the core's secant solves do converge).
fn determined(
    cam: &RefCamera,
    crop: &RefCrop,
    t_frame: f64,
    v: UnitQuaternion<f64>,
    orient: &dyn Fn(f64) -> Result<UnitQuaternion<f64>, TimelineError>,
) -> bool {
    let warp = ExactWarp {
        camera: cam,
        t_frame,
        virtual_orientation: v,
        orientation: orient,
    };
    crop.points
        .iter()
        .all(|&[x, y]| warp.source(x, y).is_ok_and(|s| s.converged))
}

fn to_ref(q: Quat) -> UnitQuaternion<f64> {
    let [w, x, y, z] = q.to_f64();
    UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z))
}

proptest! {
    // 256 cases (about 6 s in the test profile), or PROPTEST_CASES; a camera Camera::new
    // refuses is rejected.
    #![proptest_config(ProptestConfig {
        max_global_rejects: 1024,
        ..ProptestConfig::default()
    })]

    #[test]
    fn the_crop_leaves_the_frame_only_where_the_physical_view_does(c in case()) {
        let Ok(camera) = Camera::new(&c.cam) else {
            return Err(TestCaseError::reject("a camera Camera::new refuses"));
        };
        let rcam = RefCamera {
            width: c.cam.width,
            height: c.cam.height,
            fx: c.cam.fx,
            fy: c.cam.fy,
            cx: c.cam.cx,
            cy: c.cam.cy,
            readout_time: c.cam.readout_time,
            readout: match c.cam.direction {
                ReadoutDirection::TopToBottom => Readout::TopToBottom,
                ReadoutDirection::BottomToTop => Readout::BottomToTop,
            },
            k1: c.cam.distortion[0],
            k2: c.cam.distortion[1],
        };
        // The frames begin after the row-time margin above row 0 is covered, and the
        // log runs past the last frame's margin below its last row.
        let lead = c.cam.readout_time * (ROW_TIME_MARGIN / c.cam.height as f64 + 1.0) + 0.01;
        let frames: Vec<f64> = (0..FRAMES).map(|k| lead + k as f64 / FPS).collect();
        let duration = frames[FRAMES - 1] + 2.0 * lead + 0.01;
        let q0 = UnitQuaternion::from_scaled_axis(Vector3::from(c.start));
        let samples = integrate(&c.motion, q0, duration);

        // The core's Q30 timeline, and the f64 orientations it was quantised from.
        let mut tl: Box<Timeline<4096>> = Box::default();
        for &(t, q) in &samples {
            let v = q.quaternion();
            let cq = Quat::from_f64([v.w, v.i, v.j, v.k]).unwrap();
            tl.push(Instant::from_secs_f64(t), cq).unwrap();
        }
        let rtl = ReferenceTimeline::from_entries(samples).unwrap();
        let orient = |t: f64| rtl.orientation_at(t);

        let mut p = BellParams::with_crop(CropParams::with_margin(Q30::from_num(c.margin)));
        p.horizon = [HorizonLock::Off, HorizonLock::Roll, HorizonLock::RollPitch][c.horizon];
        let mut la: Lookahead<4> = Lookahead::new(&camera, &p, c.ahead).unwrap();
        let mut dense = RefCropParams::with_margin(c.margin);
        dense.rows = 65;
        dense.columns = 17;
        dense.guard = 0.0;
        dense.curvature = false;
        let crop = RefCrop::new(&rcam, &dense).unwrap();

        let mut outputs = Vec::with_capacity(FRAMES);
        for &t in &frames {
            if let Some(r) = la.push(&camera, Instant::from_secs_f64(t), tl.as_ref()).unwrap() {
                outputs.push(r);
            }
        }
        while let Some(r) = la.flush(&camera, tl.as_ref()) {
            outputs.push(r);
        }
        prop_assert_eq!(outputs.len(), FRAMES);
        for r in outputs {
            let t = r.t_frame.as_secs_f64();
            let o = r.output.map_err(|e| TestCaseError::fail(format!("t = {t}: {e:?}")))?;
            let v = to_ref(o.orientation);
            let e = crop.evaluate(&rcam, t, &v, &orient, true).unwrap();
            // Frames the reference cannot solve are skipped (`determined`): 4 of the
            // 40,000 frames of a 1,000-case run, but up to 11 of 40 in one case at 10 rad/s
            // with a 26 ms readout on a narrow lens.
            if !e.fits && !determined(&rcam, &crop, t, v, &orient) {
                continue;
            }
            if !e.fits {
                let ep = crop.evaluate(&rcam, t, &to_ref(o.physical), &orient, true).unwrap();
                prop_assert!(
                    !ep.fits && o.status == CropStatus::Infeasible,
                    "t = {t}: the crop leaves the frame by {:.4} px while the physical view \
                     fits ({}); core status {:?}",
                    e.overshoot,
                    ep.fits,
                    o.status
                );
            }
        }
    }
}
