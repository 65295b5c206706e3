//! The whole pipeline against any sequence of driver events: `Stabilizer` takes samples
//! with any counts (full scale included) at any timer readings (backwards, repeated,
//! jumps of up to 2³¹ µs, the 32-bit wrap), bus errors, FIFO overflows, VSYNCs at any
//! time and main-loop calls at any time, for any filter, camera, calibration and virtual
//! camera a user can configure — and never panics. Tests build with overflow checks, so
//! an unhandled overflow anywhere on the path (fusion, timeline, smoother, strips, the
//! streamed exact mesh) fails here.
//!
//! Besides not panicking, what the pipeline promises is checked on every step:
//! - the fault counters never decrease;
//! - the physical and virtual orientations stay unit quaternions (|q| within 1e-6);
//! - a fresh frame, and only a fresh frame, carries its warp problem, and its exact mesh
//!   streams without a lookup error (`StreamError::Warp` cannot happen for a fresh frame:
//!   its timeline still covers the lookups it was built from); a fallback streams its
//!   strips;
//! - the streamed bytes are one GWMT table that the wire parser accepts, of the camera's
//!   size and the grid's vertex count, and its CRC is the one `stream_gwmt` returned.

use gyrowarp_core::camera::{Camera, CameraConfig, ReadoutDirection};
use gyrowarp_core::fusion::FilterKind;
use gyrowarp_core::imu::{AccelRange, Calibration, CalibrationConfig, GyroRange};
use gyrowarp_core::math::{Quat, Q30};
use gyrowarp_core::pipeline::{
    stream_gwmt, Faults, FrameOutput, ImuInput, RawReading, Stabilizer, StabilizerConfig,
    StreamError, VirtualCamera, WarpSource,
};
use gyrowarp_core::smoother::{BellParams, CropParams, HorizonLock};
use gyrowarp_core::timeline::TimeMap;
use gyrowarp_core::warp::wire::{Packet, Repr};
use gyrowarp_core::warp::MeshGrid;
use proptest::prelude::*;

/// One thing the driver loop can do.
#[derive(Debug, Clone)]
enum Op {
    /// A sample `dt` µs after the previous event (wrapping the 32-bit timer).
    Sample {
        dt: i64,
        gyro: [i16; 3],
        accel: [i16; 3],
    },
    Bus,
    Overflow,
    /// A VSYNC `dt` µs after the previous event.
    Vsync {
        dt: i64,
    },
    /// A main-loop step `dt` µs after the previous event.
    Service {
        dt: i64,
    },
}

/// µs steps: mostly an IMU period, sometimes a frame, a stall, backwards, a huge jump.
fn step() -> impl Strategy<Value = i64> {
    prop_oneof![
        8 => 100i64..=2_000,
        2 => 0i64..=40_000,
        1 => -5_000i64..=0,
        1 => 40_000i64..=2_000_000,
        1 => i32::MIN as i64..=i32::MAX as i64,
    ]
}

/// Counts: a gentle motion most of the time, anything (full scale included) sometimes.
fn counts(gentle: i16) -> impl Strategy<Value = [i16; 3]> {
    prop_oneof![
        4 => prop::array::uniform3(-gentle..=gentle),
        1 => prop::array::uniform3(any::<i16>()),
        1 => prop::array::uniform3(prop_oneof![Just(i16::MIN), Just(i16::MAX), Just(0i16)]),
    ]
}

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        12 => (step(), counts(400), counts(9_000))
            .prop_map(|(dt, gyro, accel)| Op::Sample { dt, gyro, accel }),
        1 => Just(Op::Bus),
        1 => Just(Op::Overflow),
        2 => step().prop_map(|dt| Op::Vsync { dt }),
        6 => step().prop_map(|dt| Op::Service { dt }),
    ]
}

/// A camera a user could configure (`Camera::new` refuses the rest; those cases are
/// discarded).
fn camera() -> impl Strategy<Value = CameraConfig> {
    (
        (16u32..=1920, 16u32..=1080),
        50.0f64..3000.0,
        0.8f64..1.25,
        (0.0f64..1.0, 0.0f64..1.0),
        prop_oneof![Just(0.0), 0.0f64..0.04],
        any::<bool>(),
        prop_oneof![
            Just([0.0, 0.0]),
            (-0.4f64..0.2, -0.1f64..0.1).prop_map(|(a, b)| [a, b])
        ],
    )
        .prop_map(
            |((width, height), fx, aspect, (px, py), readout_time, up, distortion)| CameraConfig {
                width,
                height,
                fx,
                fy: fx * aspect,
                cx: px * (width - 1) as f64,
                cy: py * (height - 1) as f64,
                readout_time,
                direction: [ReadoutDirection::TopToBottom, ReadoutDirection::BottomToTop]
                    [usize::from(up)],
                distortion,
                frame_period: None,
            },
        )
}

fn calibration() -> impl Strategy<Value = CalibrationConfig> {
    (
        prop::array::uniform3(-0.1f64..0.1),
        prop::array::uniform3(-0.05f64..0.05),
        prop::array::uniform3(-0.05f64..0.05),
        prop::array::uniform3(-0.05f64..0.05),
        prop_oneof![Just(0.0), 0.0f64..0.01],
    )
        .prop_map(|(bias, scale, rot, cross, lowpass)| CalibrationConfig {
            gyro_bias: bias,
            gyro_scale: scale.map(|s| 1.0 + s),
            gyro_cross_axis: cross,
            imu_rotation: rot,
            gyro_lowpass: lowpass,
            ..CalibrationConfig::default()
        })
}

fn virtual_camera() -> impl Strategy<Value = VirtualCamera> {
    prop_oneof![
        1 => Just(VirtualCamera::Lock),
        4 => (0.01f64..=0.45, 0u8..3).prop_map(|(m, h)| {
            let mut p = BellParams::with_crop(CropParams::with_margin(Q30::from_num(m)));
            p.horizon = [HorizonLock::Off, HorizonLock::Roll, HorizonLock::RollPitch]
                [h as usize];
            VirtualCamera::Bell(p)
        }),
    ]
}

fn config() -> impl Strategy<Value = StabilizerConfig> {
    (
        0usize..4,
        any::<bool>(),
        0usize..5,
        0usize..4,
        calibration(),
        (-0.05f64..0.05, -1e-3f64..1e-3),
        (
            1u32..100_000,
            prop_oneof![Just(0u32), 5_000u32..100_000],
            0u32..10,
        ),
        virtual_camera(),
    )
        .prop_filter_map(
            "a calibration Calibration::new refuses",
            |(f, rest_bias, g, a, cal, (offset, drift), (stall, period, hold), vc)| {
                Some(StabilizerConfig {
                    gyro_range: [
                        GyroRange::Dps125,
                        GyroRange::Dps250,
                        GyroRange::Dps500,
                        GyroRange::Dps1000,
                        GyroRange::Dps2000,
                    ][g],
                    accel_range: [
                        AccelRange::G2,
                        AccelRange::G4,
                        AccelRange::G8,
                        AccelRange::G16,
                    ][a],
                    calibration: Calibration::new(&cal).ok()?,
                    filter: FilterKind::ALL[f],
                    rest_bias,
                    time_map: TimeMap::from_f64(offset, drift),
                    stall_timeout_us: stall,
                    frame_period_us: period,
                    hold_frames: hold,
                    virtual_camera: vc,
                })
            },
        )
}

fn is_unit(q: Quat) -> bool {
    let n = q.to_f64().iter().map(|x| x * x).sum::<f64>().sqrt();
    (n - 1.0).abs() < 1e-6
}

/// Every counter of `now` is at least that of `before`.
fn counters_grow(before: &Faults, now: &Faults) -> bool {
    let f = |x: &Faults| {
        [
            x.bus_errors,
            x.fifo_overflows,
            x.rejected_samples,
            x.timeline_errors,
            x.imu_stalls,
            x.missing_vsync,
            x.superseded_frames,
            x.warp_errors,
            x.smoother_errors,
            x.crop_infeasible,
            x.timer_wraps,
            x.fallbacks,
        ]
    };
    f(before).iter().zip(f(now)).all(|(a, b)| *a <= b)
}

/// The mesh cell: large enough that a 1920 × 1080 frame's exact mesh stays quick in a
/// debug build.
const CELL: u16 = 96;

/// A finished frame: a fresh one carries its warp problem and streams its exact mesh
/// without a lookup error, a fallback streams its strips; the bytes parse as one table.
fn check_frame<const T: usize, const S: usize>(
    f: FrameOutput<'_, T, S>,
    grid: MeshGrid,
    bytes: &mut Vec<u8>,
) -> Result<(), TestCaseError> {
    prop_assert_eq!(f.warp.is_some(), f.source == WarpSource::Fresh);
    if let Some(w) = f.warp {
        prop_assert!(is_unit(w.virtual_orientation));
        prop_assert_eq!(w.t_frame, f.t_frame);
    }
    bytes.clear();
    let streamed = stream_gwmt(f.mesh(), f.frame, CELL, |b: &[u8]| {
        bytes.extend_from_slice(b);
        Ok::<(), ()>(())
    });
    let crc = match streamed {
        Ok(crc) => crc,
        Err(e) => {
            let e: StreamError<()> = e;
            return Err(TestCaseError::fail(format!(
                "frame {} ({:?}) did not stream: {e:?}",
                f.frame, f.source
            )));
        }
    };
    let packet = Packet::new_checked(&bytes[..])
        .map_err(|e| TestCaseError::fail(format!("frame {}: {e:?}", f.frame)))?;
    let table = Repr::parse(&packet)
        .map_err(|e| TestCaseError::fail(format!("frame {}: {e:?}", f.frame)))?;
    prop_assert_eq!(table.frame, f.frame);
    prop_assert_eq!(packet.checksum(), crc);
    prop_assert_eq!(
        (u32::from(packet.width()), u32::from(packet.height())),
        (f.camera.width(), f.camera.height())
    );
    prop_assert_eq!(
        (packet.cols(), packet.rows(), packet.cell()),
        (grid.cols, grid.rows, CELL)
    );
    Ok(())
}

proptest! {
    // 256 cases (about 1 s), or PROPTEST_CASES; about 1 camera in 7 is one Camera::new
    // refuses, so as many rejects as cases are allowed.
    #![proptest_config(ProptestConfig {
        max_global_rejects: ProptestConfig::default().cases,
        ..ProptestConfig::default()
    })]

    #[test]
    fn the_pipeline_takes_any_driver_events(
        cfg in config(),
        cam in camera(),
        t0 in any::<u32>(),
        ops in prop::collection::vec(op(), 1..400),
    ) {
        let Ok(camera) = Camera::new(&cam) else {
            return Err(TestCaseError::reject("a camera Camera::new refuses"));
        };
        let Ok(mut s) = Stabilizer::<64, 8>::new(cfg, camera) else {
            return Err(TestCaseError::reject("a configuration Stabilizer::new refuses"));
        };
        let grid = MeshGrid::covering(&camera, CELL).unwrap();
        let advance = |now: u32, dt: i64| now.wrapping_add(dt as i32 as u32);
        let mut now = t0;
        let mut faults = *s.faults();
        let mut bytes = Vec::new();
        for op in ops {
            match op {
                Op::Sample { dt, gyro, accel } => {
                    now = advance(now, dt);
                    s.push_imu(ImuInput::Sample(RawReading { timer_us: now, gyro, accel }));
                }
                Op::Bus => s.push_imu(ImuInput::BusError),
                Op::Overflow => s.push_imu(ImuInput::FifoOverflow),
                Op::Vsync { dt } => {
                    now = advance(now, dt);
                    s.frame_start(now);
                    // A VSYNC answers a frame still waiting with its fallback: the loop
                    // takes it before servicing the new one.
                    if let Some(f) = s.take_output() {
                        check_frame(f, grid, &mut bytes)?;
                    }
                }
                Op::Service { dt } => {
                    now = advance(now, dt);
                    if let Some(f) = s.service(now) {
                        check_frame(f, grid, &mut bytes)?;
                    }
                }
            }
            prop_assert!(counters_grow(&faults, s.faults()), "{:?} → {:?}", faults, s.faults());
            faults = *s.faults();
            prop_assert!(is_unit(s.orientation()));
            prop_assert!(is_unit(s.motion()));
            if let Some(q) = s.virtual_orientation() {
                prop_assert!(is_unit(q));
            }
        }
    }
}
