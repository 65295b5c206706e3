//! The numbers: at 1920 × 1080, a 20 ms readout and rates up to 10 rad/s, the
//! core's 16-px mesh, interpolated bilinearly as a warper does, stays within 1/16 px (the
//! DW100's resolution) of the exact mapping at every sampled pixel; and the strip-count
//! table of docs/warp-accuracy.md.
//!
//! Both implementations interpolate the same orientation samples (2 kHz) of an analytic
//! trajectory: the core on its fixed-point `Timeline`, the reference on its f64
//! `ReferenceTimeline`.

use gyrowarp_core::camera::{Camera, CameraConfig, ReadoutDirection};
use gyrowarp_core::math::Quat;
use gyrowarp_core::time::Instant;
use gyrowarp_core::timeline::{TimeMap, Timeline};
use gyrowarp_core::warp::{mesh, FrameWarp, MeshFit, MeshGrid, StripTable, Vertex, VertexStatus};
use gyrowarp_sim::reference::warp::analysis::{self, ErrorStats, Grid};
use gyrowarp_sim::reference::warp::{ExactWarp, Readout, RefCamera};
use gyrowarp_sim::reference::{ReferenceTimeline, TimeMap as RefTimeMap};
use nalgebra::{UnitQuaternion, Vector3};

const W: u32 = 1920;
const H: u32 = 1080;
const F: f64 = 1000.0;
const READOUT: f64 = 0.020;
const SAMPLE_DT: f64 = 0.0005;

/// A motion: the orientation as a function of time.
type Motion = fn(f64) -> UnitQuaternion<f64>;

fn constant(axis: [f64; 3], rate: f64) -> impl Fn(f64) -> UnitQuaternion<f64> {
    let a = Vector3::from(axis).normalize();
    move |t| UnitQuaternion::from_scaled_axis(a * rate * t)
}

fn pitch(t: f64) -> UnitQuaternion<f64> {
    constant([1.0, 0.0, 0.0], 10.0)(t)
}
fn yaw(t: f64) -> UnitQuaternion<f64> {
    constant([0.0, 1.0, 0.0], 10.0)(t)
}
fn roll(t: f64) -> UnitQuaternion<f64> {
    constant([0.0, 0.0, 1.0], 10.0)(t)
}
fn oblique(t: f64) -> UnitQuaternion<f64> {
    constant([1.0, -0.7, 0.4], 10.0)(t)
}
/// A shaking drone: three sinusoids whose rate peaks near 10 rad/s, on a level attitude.
fn shake(t: f64) -> UnitQuaternion<f64> {
    use std::f64::consts::TAU;
    let v = Vector3::new(
        0.08 * (TAU * 12.0 * t).sin(),
        0.05 * (TAU * 19.0 * t + 1.0).sin(),
        0.03 * (TAU * 31.0 * t + 2.0).sin(),
    );
    UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3) * UnitQuaternion::from_scaled_axis(v)
}

struct Case {
    name: &'static str,
    motion: Motion,
    distortion: [f64; 2],
}

fn cases() -> Vec<Case> {
    vec![
        Case {
            name: "pitch 10 rad/s",
            motion: pitch,
            distortion: [0.0; 2],
        },
        Case {
            name: "yaw 10 rad/s",
            motion: yaw,
            distortion: [0.0; 2],
        },
        Case {
            name: "roll 10 rad/s",
            motion: roll,
            distortion: [0.0; 2],
        },
        Case {
            name: "oblique 10 rad/s",
            motion: oblique,
            distortion: [0.0; 2],
        },
        Case {
            name: "shake",
            motion: shake,
            distortion: [0.0; 2],
        },
        Case {
            name: "oblique, lens k1=-0.12 k2=0.03",
            motion: oblique,
            distortion: [-0.12, 0.03],
        },
    ]
}

/// The samples of a motion around a frame at `t0` (covering the readout with margin).
fn samples(motion: Motion, t0: f64) -> Vec<(f64, UnitQuaternion<f64>)> {
    let k0 = ((t0 - 0.004) / SAMPLE_DT).floor() as i64;
    let n = ((READOUT + 0.008) / SAMPLE_DT).ceil() as i64;
    (k0..k0 + n)
        .map(|k| {
            let t = k as f64 * SAMPLE_DT;
            (t, motion(t))
        })
        .collect()
}

/// Largest rate along the samples (rad/s), from consecutive orientations.
fn max_rate(s: &[(f64, UnitQuaternion<f64>)]) -> f64 {
    s.windows(2)
        .map(|w| w[0].1.angle_to(&w[1].1) / (w[1].0 - w[0].0))
        .fold(0.0, f64::max)
}

struct Frame {
    t0: f64,
    qv: UnitQuaternion<f64>,
    ref_cam: RefCamera,
    cam: Camera,
    core_tl: Timeline<128>,
    ref_tl: ReferenceTimeline,
}

fn frame(case: &Case, t0: f64) -> Frame {
    frame_with(case, t0, true)
}

/// `offset`: the virtual camera is turned by 0.03 rad from the real one's mid-readout
/// orientation (a stabilized view); without it, the warp only corrects the rolling
/// shutter.
fn frame_with(case: &Case, t0: f64, offset: bool) -> Frame {
    let s = samples(case.motion, t0);
    assert!(max_rate(&s) < 10.5, "{}: {}", case.name, max_rate(&s));
    let mut core_tl: Timeline<128> = Timeline::new(TimeMap::default());
    for (t, q) in &s {
        let q = Quat::from_f64([q.w, q.i, q.j, q.k]).unwrap();
        core_tl.push(Instant::from_secs_f64(*t), q).unwrap();
    }
    let ref_tl = ReferenceTimeline::from_entries(s).unwrap();
    let mut cfg = CameraConfig::pinhole(W, H, F, F, (W as f64 - 1.0) / 2.0, (H as f64 - 1.0) / 2.0);
    cfg.readout_time = READOUT;
    cfg.distortion = case.distortion;
    cfg.frame_period = Some(1.0 / 30.0);
    let cam = Camera::new(&cfg).unwrap();
    let ref_cam = RefCamera {
        width: W,
        height: H,
        fx: F,
        fy: F,
        cx: cfg.cx,
        cy: cfg.cy,
        readout_time: READOUT,
        readout: Readout::TopToBottom,
        k1: case.distortion[0],
        k2: case.distortion[1],
    };
    // The virtual camera looks where the real one did mid-readout, turned by 0.03 rad:
    // the border then maps partly outside the frame, and the mapping is a real rotation.
    let turn = if offset {
        Vector3::new(0.01, -0.025, 0.015)
    } else {
        Vector3::zeros()
    };
    let qv = (case.motion)(t0 + READOUT / 2.0) * UnitQuaternion::from_scaled_axis(turn);
    Frame {
        t0,
        qv,
        ref_cam,
        cam,
        core_tl,
        ref_tl,
    }
}

fn core_quat(q: &UnitQuaternion<f64>) -> Quat {
    Quat::from_f64([q.w, q.i, q.j, q.k]).unwrap()
}

impl Frame {
    fn exact(
        &self,
    ) -> ExactWarp<
        '_,
        impl Fn(f64) -> Result<UnitQuaternion<f64>, gyrowarp_sim::reference::TimelineError> + '_,
    > {
        let map = RefTimeMap::default();
        ExactWarp {
            camera: &self.ref_cam,
            t_frame: self.t0,
            virtual_orientation: self.qv,
            orientation: move |t| self.ref_tl.orientation_at_camera_time(t, &map),
        }
    }

    fn core_mesh(&self, cell: u16, fit: MeshFit) -> (MeshGrid, Vec<Vertex>) {
        let warp = FrameWarp::new(
            &self.cam,
            Instant::from_secs_f64(self.t0),
            core_quat(&self.qv),
            &self.core_tl,
        );
        let grid = MeshGrid::covering(&self.cam, cell).unwrap();
        let mut v = vec![Vertex::default(); grid.len()];
        let mut scratch = vec![[0i32; 2]; 2 * grid.cols as usize];
        let stats = mesh::build_mesh_fit(&warp, grid, fit, &mut v, &mut scratch).unwrap();
        assert_eq!(stats.not_converged, 0, "{stats:?}");
        assert!(stats.max_iterations < 16, "{stats:?}");
        (grid, v)
    }
}

/// Bilinear error of the core's mesh at `pixels`, against the exact mapping: (total,
/// approximation = the reference's own vertices of the same fit interpolated, and
/// quantisation = core vertices − reference vertices).
fn mesh_error(
    f: &Frame,
    cell: u16,
    fit: MeshFit,
    pixels: &[[f64; 2]],
) -> (ErrorStats, ErrorStats, ErrorStats) {
    let (grid, v) = f.core_mesh(cell, fit);
    let g = Grid {
        cols: grid.cols as usize,
        rows: grid.rows as usize,
        cell: cell as usize,
    };
    let exact = f.exact();
    let core_vals: Vec<[f64; 2]> = v.iter().map(|v| v.to_f64()).collect();
    let usable = |k: usize| {
        matches!(
            v[k].status,
            VertexStatus::Valid | VertexStatus::OutsideFrame
        )
    };
    // The exact vertices: quantisation (core vertex − exact vertex) and the pure
    // approximation (exact vertices interpolated − exact pixel).
    let ex_mesh = analysis::exact_mesh(&exact, &g).unwrap();
    let ex_vals: Vec<[f64; 2]> = match fit {
        MeshFit::Exact => ex_mesh.iter().map(|p| p.src).collect(),
        MeshFit::Balanced | MeshFit::Fast | MeshFit::Sparse => {
            analysis::balanced_mesh(&exact, &g, &ex_mesh).unwrap()
        }
    };
    let mut quant = ErrorStats::default();
    for (k, (c, e)) in core_vals.iter().zip(&ex_vals).enumerate() {
        if usable(k) {
            quant.add_points(*c, *e, g.position(k % g.cols, k / g.cols));
        }
    }
    let (mut total, mut approx) = (ErrorStats::default(), ErrorStats::default());
    for p in pixels {
        let e = exact.source(p[0], p[1]).unwrap();
        if !e.valid {
            continue;
        }
        if let Some(s) = analysis::bilinear(&g, &core_vals, &usable, p[0], p[1]) {
            total.add_points(s, e.src, *p);
        }
        if let Some(s) = analysis::bilinear(&g, &ex_vals, &|_| true, p[0], p[1]) {
            approx.add_points(s, e.src, *p);
        }
    }
    (total, approx, quant)
}

/// Every 4th pixel in x and y, offset by 1 and by 3: inside each 16-px cell this hits
/// 16 points including the cell's centre, where bilinear error peaks.
fn mesh_test_pixels() -> Vec<[f64; 2]> {
    let cam = RefCamera {
        width: W,
        height: H,
        fx: F,
        fy: F,
        cx: 0.0,
        cy: 0.0,
        readout_time: READOUT,
        readout: Readout::TopToBottom,
        k1: 0.0,
        k2: 0.0,
    };
    let mut pixels: Vec<[f64; 2]> = analysis::sample_pixels(&cam, 4, 1).collect();
    pixels.extend(analysis::sample_pixels(&cam, 8, 8));
    pixels
}

#[test]
fn mesh_16px_is_within_a_sixteenth_of_a_pixel_at_10_rad_s() {
    let pixels = mesh_test_pixels();
    for case in cases() {
        for t0 in [0.1, 0.2337] {
            let f = frame(&case, t0);
            let (exact_fit, _, _) = mesh_error(&f, 16, MeshFit::Exact, &pixels);
            let (total, approx, quant) = mesh_error(&f, 16, MeshFit::Balanced, &pixels);
            println!(
                "{:<32} t0={t0}: exact vertices max {:.5} | balanced: total max {:.5} rms {:.5} px, approx max {:.5}, quant max {:.5}, n={}",
                case.name, exact_fit.max, total.max, total.rms(), approx.max, quant.max, total.n
            );
            assert!(
                total.n > 100_000,
                "{}: only {} pixels measured",
                case.name,
                total.n
            );
            assert!(total.max < 1.0 / 16.0, "{}: {:?}", case.name, total);
            assert!(quant.max < 2e-3, "{}: quantisation {:?}", case.name, quant);
        }
    }
}

/// The fast path (`MeshFit::Fast`: orientation knots in source time, forward
/// differences, curvature balancing) against the same exact mapping and pixels as the
/// exact mesh above; "vertex" is the fast vertices against the reference's balanced ones.
#[test]
fn fast_mesh_against_the_exact_mapping() {
    // Pinhole cases only: with a lens the fast fit builds the exact balanced mesh.
    assert!(fit_against_the_exact_mapping(MeshFit::Fast, false) < 1.0 / 16.0);
}

/// The sparse path (`MeshFit::Sparse`: every 16th point of a row solved on the knots, or
/// exactly with a lens, refined to every 8th and 4th where the check fails, checked
/// cubics between; balanced with the centre errors refined from every 32nd centre),
/// every case including the lens.
#[test]
fn sparse_mesh_against_the_exact_mapping() {
    assert!(fit_against_the_exact_mapping(MeshFit::Sparse, true) < 1.0 / 16.0);
}

/// The worst total error of `fit` over the cases (the lens case too with `lens`), both
/// instants, each case's line printed.
fn fit_against_the_exact_mapping(fit: MeshFit, lens: bool) -> f64 {
    let pixels = mesh_test_pixels();
    let mut worst = 0.0f64;
    for case in cases().iter().filter(|c| lens || c.distortion == [0.0; 2]) {
        for t0 in [0.1, 0.2337] {
            let f = frame(case, t0);
            let (total, _, vertex) = mesh_error(&f, 16, fit, &pixels);
            println!(
                "{fit:?} {:<32} t0={t0}: total max {:.5} rms {:.5} px, vertex vs reference balanced max {:.5}, n={}",
                case.name,
                total.max,
                total.rms(),
                vertex.max,
                total.n
            );
            assert!(total.n > 100_000, "{}: {}", case.name, total.n);
            worst = worst.max(total.max);
        }
    }
    println!("{fit:?} mesh worst: {worst:.5} px");
    worst
}

#[test]
fn mesh_16px_every_pixel_of_one_frame() {
    // The hardest case for the row-time coupling (pitch moves the image vertically) at
    // every single pixel of the frame.
    let case = &cases()[0];
    let f = frame(case, 0.15);
    let pixels: Vec<[f64; 2]> = analysis::sample_pixels(&f.ref_cam, 1, 0).collect();
    assert_eq!(pixels.len(), (W * H) as usize);
    let (total, _, _) = mesh_error(&f, 16, MeshFit::Balanced, &pixels);
    println!(
        "every pixel, {}: max {:.5} rms {:.5} n={}",
        case.name,
        total.max,
        total.rms(),
        total.n
    );
    assert!(total.n > 1_500_000);
    assert!(total.max < 1.0 / 16.0, "{total:?}");
}

#[test]
fn core_strips_match_the_reference_strips() {
    for case in [&cases()[3], &cases()[4]] {
        for on_knots in [false, true] {
            strips_against_the_reference(case, on_knots);
        }
    }
}

/// The core's 32 strips (row times by the iteration, or on the knots with the rotations
/// interpolated between them) against the reference's held strips.
fn strips_against_the_reference(case: &Case, on_knots: bool) {
    let f = frame(case, 0.1);
    let warp = FrameWarp::new(
        &f.cam,
        Instant::from_secs_f64(f.t0),
        core_quat(&f.qv),
        &f.core_tl,
    );
    let strips = if on_knots {
        let knots =
            gyrowarp_core::warp::Knots::<{ gyrowarp_core::warp::DEFAULT_KNOTS }>::new(&warp)
                .unwrap();
        StripTable::<32>::build_on_knots(&warp, &knots).unwrap()
    } else {
        StripTable::<32>::build(&warp).unwrap()
    };
    let exact = f.exact();
    let refs = analysis::Strips::build(&exact, 32, analysis::StripMode::Held).unwrap();
    let mut e = ErrorStats::default();
    for p in analysis::sample_pixels(&f.ref_cam, 37, 5) {
        let to_px = |v: f64| (v * 65536.0) as i32;
        let Some(c) = strips.map(to_px(p[0]), to_px(p[1])) else {
            continue;
        };
        let c = [c[0] as f64 / 65536.0, c[1] as f64 / 65536.0];
        let r = refs.source(&f.ref_cam, p[0], p[1]).unwrap();
        e.add_points(c, r, p);
    }
    println!(
        "core strips (on knots: {on_knots}) vs reference strips, {}: max {:.6} px",
        case.name, e.max
    );
    assert!(e.n > 1000);
    assert!(e.max < 2e-3, "{e:?}");
}

#[test]
fn strip_count_table() {
    let ref_cam_dummy = RefCamera {
        width: W,
        height: H,
        fx: F,
        fy: F,
        cx: 0.0,
        cy: 0.0,
        readout_time: READOUT,
        readout: Readout::TopToBottom,
        k1: 0.0,
        k2: 0.0,
    };
    let pixels: Vec<[f64; 2]> = analysis::sample_pixels(&ref_cam_dummy, 8, 3).collect();
    let counts = [1, 2, 4, 8, 16, 32, 64, 128, 256, 540, 1080];
    let all = cases();
    let names: Vec<&str> = all.iter().take(5).map(|c| c.name).collect();
    let mut reach_pitch = None;
    for offset in [false, true] {
        let mut held = vec![vec![ErrorStats::default(); 5]; counts.len()];
        let mut interp = held.clone();
        for (c, case) in all.iter().take(5).enumerate() {
            let f = frame_with(case, 0.1, offset);
            let exact = f.exact();
            let ex: Vec<_> = pixels
                .iter()
                .map(|p| exact.source(p[0], p[1]).unwrap())
                .collect();
            let rows = analysis::strip_table(&exact, &counts, &pixels, &ex).unwrap();
            for (k, r) in rows.iter().enumerate() {
                held[k][c] = r.held;
                interp[k][c] = r.interpolated;
            }
        }
        println!(
            "\nmax error, px (held | interpolated); virtual camera {}",
            if offset {
                "turned 0.03 rad from the real one (stabilized)"
            } else {
                "= real one at mid-readout (rolling-shutter correction only)"
            }
        );
        println!("| S | pitch | yaw | roll | oblique | shake |");
        println!("|---:|---|---|---|---|---|");
        for (k, &s) in counts.iter().enumerate() {
            let cells: Vec<String> = (0..5)
                .map(|c| format!("{:.3} \\| {:.4}", held[k][c].max, interp[k][c].max))
                .collect();
            println!("| {s} | {} |", cells.join(" | "));
        }
        for (c, name) in names.iter().enumerate() {
            let r_h = counts
                .iter()
                .zip(&held)
                .find(|(_, e)| e[c].max < 1.0 / 16.0)
                .map(|t| *t.0);
            let r_i = counts
                .iter()
                .zip(&interp)
                .find(|(_, e)| e[c].max < 1.0 / 16.0)
                .map(|t| *t.0);
            println!("{name}: 1/16 px reached at S = {r_h:?} (held), {r_i:?} (interpolated)");
            if !offset && c == 0 {
                reach_pitch = r_i;
                // Pure pitch, rolling-shutter correction only: a source row does not
                // depend on x, so held strips fall as 1/S and knots as 1/S².
                for k in 1..counts.len() {
                    assert!(
                        held[k][c].max < held[k - 1][c].max * 0.75,
                        "S={}",
                        counts[k]
                    );
                }
            }
        }
        if offset {
            // Turned away from the real camera, the pixels of one output row come from
            // source rows (and instants) that differ along x: no layout keyed by output
            // row follows that, at any S.
            assert!(held[counts.len() - 1][2].max > 1.0);
        }
    }
    assert!(reach_pitch.is_some_and(|s| s <= 64), "{reach_pitch:?}");
}

#[test]
fn bottom_to_top_readout_mirrors_the_row_times() {
    // A pure pitch seen by a bottom-to-top sensor: the row times run the other way, so
    // the rolling-shutter shear has the opposite sign.
    let case = &cases()[0];
    let mut f = frame(case, 0.1);
    let mut cfg = CameraConfig::pinhole(W, H, F, F, f.ref_cam.cx, f.ref_cam.cy);
    cfg.readout_time = READOUT;
    cfg.direction = ReadoutDirection::BottomToTop;
    f.cam = Camera::new(&cfg).unwrap();
    f.ref_cam.readout = Readout::BottomToTop;
    let pixels: Vec<[f64; 2]> = analysis::sample_pixels(&f.ref_cam, 16, 5).collect();
    let (total, _, _) = mesh_error(&f, 16, MeshFit::Balanced, &pixels);
    assert!(total.max < 1.0 / 16.0, "{total:?}");
    // And it differs from the top-to-bottom mapping by the shear.
    let top = frame(case, 0.1);
    let a = top.exact().source(960.0, 100.0).unwrap();
    let b = f.exact().source(960.0, 100.0).unwrap();
    assert!((a.src[1] - b.src[1]).abs() > 10.0, "{a:?} {b:?}");
}

/// The GWMT table as the board streams it (`stream_gwmt`, 64-px cells, 16 strips),
/// parsed back: a fresh frame's exact vertices against the f64 reference's exact mapping
/// at the vertices (what the warper then interpolates), and the strips' vertices, which
/// the board sent before and still sends for a fallback frame.
#[test]
fn the_boards_streamed_table_holds_the_exact_vertices() {
    use gyrowarp_core::pipeline::{stream_gwmt, MeshSource};
    use gyrowarp_core::warp::wire::{Packet, Repr};
    let streamed = |mesh: MeshSource<'_, Timeline<128>, 16>| {
        let mut bytes = Vec::new();
        stream_gwmt(mesh, 0, 64, |b: &[u8]| {
            bytes.extend_from_slice(b);
            Ok::<(), ()>(())
        })
        .unwrap();
        let p = Packet::new_checked(&bytes[..]).unwrap();
        let r = Repr::parse(&p).unwrap();
        (0..r.grid.len())
            .map(|k| p.vertex(k).unwrap())
            .collect::<Vec<_>>()
    };
    let px = |v: [i32; 2]| v.map(|c| c as f64 / 65536.0);
    for case in cases() {
        let f = frame(&case, 0.1);
        let warp = FrameWarp::new(
            &f.cam,
            Instant::from_secs_f64(f.t0),
            core_quat(&f.qv),
            &f.core_tl,
        );
        let strips = StripTable::<16>::build(&warp).unwrap();
        let exact_table = streamed(MeshSource::Exact(warp));
        let strip_table = streamed(MeshSource::Strips {
            camera: &f.cam,
            t_frame: warp.t_frame,
            table: &strips,
        });
        let g = Grid {
            cols: W.div_ceil(64) as usize + 1,
            rows: H.div_ceil(64) as usize + 1,
            cell: 64,
        };
        let reference = analysis::exact_mesh(&f.exact(), &g).unwrap();
        assert_eq!(reference.len(), exact_table.len());
        let (mut exact_max, mut strips_max, mut valid) = (0.0f64, 0.0f64, 0);
        for ((e, s), r) in exact_table.iter().zip(&strip_table).zip(&reference) {
            // Vertices the reference puts on the sensor (the lens case: strips have no
            // lens model, so only the exact table is compared there).
            if !r.valid {
                continue;
            }
            assert!(
                e.1,
                "{}: an exact vertex on the sensor is marked invalid",
                case.name
            );
            valid += 1;
            let d = |v: [f64; 2]| (v[0] - r.src[0]).hypot(v[1] - r.src[1]);
            exact_max = exact_max.max(d(px(e.0)));
            strips_max = strips_max.max(d(px(s.0)));
        }
        println!(
            "{:<32} board table, 64-px cells: exact vertices max {exact_max:.5} px, strip vertices max {strips_max:.3} px ({valid} on the sensor)",
            case.name
        );
        assert!(valid > g.cols * g.rows / 2, "{}: {valid}", case.name);
        assert!(exact_max < 1.0 / 256.0, "{}: {exact_max}", case.name);
        if case.distortion == [0.0; 2] {
            assert!(strips_max > 1.0, "{}: {strips_max}", case.name);
        }
    }
}

/// What the warper makes of the board's table (its camera: 640 × 480, f = 500 px, 10 ms
/// readout; the view turned 0.03 rad): the bilinear error of exact vertices against the
/// exact mapping at every 4th pixel, by cell size and rate of an oblique turn, and with
/// balanced vertices for comparison (the numbers of docs/warp-accuracy.md § The board's
/// table). The board sends exact vertices of 64-px cells.
#[test]
fn the_boards_cell_size_against_the_exact_mapping() {
    let (w, h, f, readout) = (640u32, 480u32, 500.0, 0.010);
    let ref_cam = RefCamera {
        width: w,
        height: h,
        fx: f,
        fy: f,
        cx: 319.5,
        cy: 239.5,
        readout_time: readout,
        readout: Readout::TopToBottom,
        k1: 0.0,
        k2: 0.0,
    };
    let map = RefTimeMap::default();
    let mut worst = Vec::new();
    for rate in [0.3, 1.0, 3.0, 10.0] {
        let axis = Vector3::new(0.6, -0.7, 0.4).normalize();
        let motion = move |t: f64| UnitQuaternion::from_scaled_axis(axis * rate * (t - 0.105));
        let entries = (0..200)
            .map(|k| {
                let t = 0.09 + k as f64 * SAMPLE_DT;
                (t, motion(t))
            })
            .collect();
        let timeline = ReferenceTimeline::from_entries(entries).unwrap();
        let exact = ExactWarp {
            camera: &ref_cam,
            t_frame: 0.1,
            virtual_orientation: motion(0.105)
                * UnitQuaternion::from_scaled_axis(Vector3::new(0.01, -0.025, 0.015)),
            orientation: |t| timeline.orientation_at_camera_time(t, &map),
        };
        let mut line = format!("board camera, {rate:>4} rad/s:");
        for cell in [64usize, 32, 16] {
            let g = Grid {
                cols: (w as usize).div_ceil(cell) + 1,
                rows: (h as usize).div_ceil(cell) + 1,
                cell,
            };
            let mesh = analysis::exact_mesh(&exact, &g).unwrap();
            let vertices: Vec<[f64; 2]> = mesh.iter().map(|p| p.src).collect();
            let balanced = analysis::balanced_mesh(&exact, &g, &mesh).unwrap();
            let (mut e, mut b) = (ErrorStats::default(), ErrorStats::default());
            for p in analysis::sample_pixels(&ref_cam, 4, 1) {
                let x = exact.source(p[0], p[1]).unwrap();
                if !x.valid {
                    continue;
                }
                if let Some(s) = analysis::bilinear(&g, &vertices, &|_| true, p[0], p[1]) {
                    e.add_points(s, x.src, p);
                }
                if let Some(s) = analysis::bilinear(&g, &balanced, &|_| true, p[0], p[1]) {
                    b.add_points(s, x.src, p);
                }
            }
            line += &format!("  {cell} px: exact {:.3} balanced {:.3}", e.max, b.max);
            worst.push((rate, cell, e.max, b.max));
        }
        println!("{line}");
    }
    // The curvature error falls with the square of the cell (4× per halving, within
    // 25 %), balancing halves it, and 64-px cells stay within 0.07 px (about the DW100's
    // 1/16 px) only at hover rates.
    for pair in worst.windows(2).filter(|p| p[0].0 == p[1].0) {
        let ratio = pair[0].2 / pair[1].2;
        assert!((3.0..5.0).contains(&ratio), "{pair:?}: {ratio}");
    }
    for &(rate, cell, e, b) in &worst {
        assert!(
            (0.4..0.6).contains(&(b / e)),
            "{rate} rad/s, {cell} px: {b} / {e}"
        );
        if cell == 64 {
            assert!((rate <= 0.3) == (e < 0.07), "{rate} rad/s: {e}");
        }
    }
}
