//! The firmware's sparse mesh (`MeshFit::Sparse`: nodes every 16th vertex of a row,
//! refined where a run-time check fails, checked cubics between, centre errors sparse)
//! against the balanced mesh that solves every vertex and every cell centre exactly, for
//! random cameras (size, focal length, principal point, readout time and direction,
//! radial distortion or none), random motions (a turn about any axis up to 10 rad/s with
//! a vibration on top, up to 40 Hz: the kinks of the piecewise slerp that the check must
//! catch), random virtual orientations near the physical one and 16- or 32-px cells.
//!
//! The sparse path must agree with the balanced one on which vertices are valid (away
//! from the frame edge), and must cost at most 1/16 px of accuracy against it — the
//! firmware mesh's budget: over every cell whose corners are valid, the largest distance
//! between the bilinear mesh and the exact mapping, at the vertices and at the cell
//! centres, is at most the balanced mesh's plus 1/16 px.
//!
//! It led to three fixes in `warp::sparse`: a level of a single window was accepted on
//! one fourth difference; a row's centre-error segment with no check at either end was
//! filled unchecked; and, with a lens, a window whose fourth difference is near zero
//! because f⁽⁴⁾ changes sign there passed the cubics beside it — along the row through
//! the principal point the lens makes x a quintic about cx
//! (`a_lens_row_through_the_principal_point`: 1069 × 650, f = 842 px, k₁ = 0.026,
//! k₂ = −0.043, 16-px cells, the sparse mesh 0.25 px off the exact mapping where the
//! balanced one is 0.005 px; its level-2 window at cx read Δ⁴ = 101 Px raw, the one
//! before it 722,990). With a lens the windows next to a segment's own must pass too.
//!
//! Measured with `PROPTEST_RNG_SEED=42 PROPTEST_CASES=3000` (sparse minus balanced, the
//! largest distance from the exact mapping): with a lens, the code before the fixes
//! failed the 1/16 px bound by 0.38 px (within its first 560 cases) and the code with the
//! first two by 0.072 px (within 1,606); now all 3,000 pass, 33 more than 0.001 px worse than balanced,
//! none more than 1/64 px, 0.0065 px at most. Pinhole: 0.18 px before the fixes (a
//! failure), now 113 cases above 0.001 px, 9 above 1/64 px, 0.039 px at most (the same
//! with the neighbouring windows, which are therefore asked only with a lens).

use gyrowarp_core::camera::{Camera, CameraConfig, ReadoutDirection};
use gyrowarp_core::math::Quat;
use gyrowarp_core::time::Instant;
use gyrowarp_core::timeline::{TimeMap, Timeline};
use gyrowarp_core::warp::mesh::build_mesh_fit;
use gyrowarp_core::warp::{FrameWarp, MeshFit, MeshGrid, Vertex, VertexStatus};
use proptest::prelude::*;

/// IMU rate, Hz, and the span of the log, s.
const RATE: f64 = 2000.0;
const SPAN: f64 = 0.2;
/// The frame's first row, s.
const T_FRAME: f64 = 0.08;
/// How much less accurate than the balanced mesh the sparse one may be, Px raw (1/16 px).
const TOLERANCE: i64 = 65_536 / 16;

#[derive(Debug, Clone)]
struct Case {
    cam: CameraConfig,
    /// Turn axis (any length: normalised) and rate, rad/s.
    axis: [f64; 3],
    rate: f64,
    /// Vibration: axis, amplitude (rad/s) and frequency (Hz).
    shake_axis: [f64; 3],
    shake: f64,
    shake_hz: f64,
    /// The virtual orientation: the physical one at T_FRAME + dt, turned by `offset`.
    dt: f64,
    offset: [f64; 3],
    cell: u16,
}

fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt().max(1e-9);
    v.map(|x| x / n)
}

fn case(lens: bool) -> impl Strategy<Value = Case> {
    (
        (160u32..=1280, 0.5f64..0.8),
        (0.5f64..2.0, 0.95f64..1.05, -0.03f64..0.03, -0.03f64..0.03),
        (prop_oneof![Just(0.0), 0.0f64..0.03], any::<bool>()),
        if lens {
            (-0.3f64..0.1, -0.05f64..0.05)
                .prop_map(|(a, b)| [a, b])
                .boxed()
        } else {
            Just([0.0, 0.0]).boxed()
        },
        (
            prop::array::uniform3(-1.0f64..1.0),
            prop_oneof![0.0f64..1.0, 1.0f64..10.0],
        ),
        (
            prop::array::uniform3(-1.0f64..1.0),
            prop_oneof![Just(0.0), 0.0f64..3.0],
            1.0f64..40.0,
        ),
        (-0.02f64..0.02, prop::array::uniform3(-0.03f64..0.03)),
        prop_oneof![Just(16u16), Just(32u16)],
    )
        .prop_map(
            |(
                (w, aspect),
                (f, fy, dx, dy),
                (readout_time, up),
                distortion,
                (axis, rate),
                (shake_axis, shake, shake_hz),
                (dt, offset),
                cell,
            )| {
                let h = ((w as f64 * aspect) as u32).max(90);
                let fx = f * w as f64;
                let cam = CameraConfig {
                    width: w,
                    height: h,
                    fx,
                    fy: fx * fy,
                    cx: (0.5 + dx) * (w - 1) as f64,
                    cy: (0.5 + dy) * (h - 1) as f64,
                    readout_time,
                    direction: [ReadoutDirection::TopToBottom, ReadoutDirection::BottomToTop]
                        [usize::from(up)],
                    distortion,
                    frame_period: None,
                };
                // The rolling shutter's row map y_src = g(y) has slope c ≈ ω f T_r / H; a
                // mesh is an approximation worth comparing while the stretch 1/(1 − c)
                // stays small: the rates are scaled down to c ≤ 1/2. (Beyond, near the
                // fold c → 1, a 16-px cell spans hundreds of source rows, the bilinear
                // error is pixels for either fit, and the two fits' balancing differ by
                // pixels too: 5.3 px at c = 0.94.)
                let c = (rate + shake) * fx.max(fx * fy) * readout_time / h as f64;
                let scale = if c > 0.5 { 0.5 / c } else { 1.0 };
                Case {
                    cam,
                    axis: unit(axis),
                    rate: rate * scale,
                    shake_axis: unit(shake_axis),
                    shake: shake * scale,
                    shake_hz,
                    dt,
                    offset,
                    cell,
                }
            },
        )
}

/// Hamilton product of [w, x, y, z] quaternions.
fn qmul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

/// exp of the rotation vector `r` (rad).
fn qexp(r: [f64; 3]) -> [f64; 4] {
    let a = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
    if a < 1e-12 {
        return [1.0, r[0] / 2.0, r[1] / 2.0, r[2] / 2.0];
    }
    let s = (a / 2.0).sin() / a;
    [(a / 2.0).cos(), r[0] * s, r[1] * s, r[2] * s]
}

/// The physical orientations at [`RATE`] over [`SPAN`]: R ← R exp(ω dt) with the
/// midpoint rate of the turn plus the vibration (camera axes), as f64 quaternions.
fn motion(c: &Case) -> Vec<(f64, [f64; 4])> {
    let n = (SPAN * RATE) as usize;
    let mut q = [1.0, 0.0, 0.0, 0.0];
    let mut out = vec![(0.0, q)];
    for i in 1..=n {
        let tm = (i as f64 - 0.5) / RATE;
        let s = c.shake * (std::f64::consts::TAU * c.shake_hz * tm).sin();
        let w: [f64; 3] = std::array::from_fn(|k| c.rate * c.axis[k] + s * c.shake_axis[k]);
        q = qmul(q, qexp(w.map(|x| x / RATE)));
        out.push((i as f64 / RATE, q));
    }
    out
}

/// The mesh of the case's frame with `fit`.
fn mesh(
    camera: &Camera,
    tl: &Timeline<512>,
    qv: Quat,
    cell: u16,
    fit: MeshFit,
) -> Result<Vec<Vertex>, TestCaseError> {
    let warp = FrameWarp::new(camera, Instant::from_secs_f64(T_FRAME), qv, tl);
    let grid =
        MeshGrid::covering(camera, cell).map_err(|e| TestCaseError::fail(format!("{e:?}")))?;
    let mut v = vec![Vertex::default(); grid.len()];
    let mut scratch = vec![[0i32; 2]; 2 * grid.cols as usize];
    build_mesh_fit(&warp, grid, fit, &mut v, &mut scratch)
        .map_err(|e| TestCaseError::fail(format!("{fit:?}: {e:?}")))?;
    Ok(v)
}

/// The largest distance (max-norm, Px raw) between `mesh` read bilinearly and the exact
/// mapping, at the vertices (the exact fit's vertices are the exact sources) and at the
/// centres of the cells whose four corners are valid in both.
fn worst_error(
    warp: &FrameWarp<'_, Timeline<512>>,
    grid: MeshGrid,
    mesh: &[Vertex],
    exact: &[Vertex],
) -> Result<i64, TestCaseError> {
    let (cols, rows) = (grid.cols as usize, grid.rows as usize);
    let cell = (grid.cell as i32) << 16;
    let valid =
        |k: usize| mesh[k].status == VertexStatus::Valid && exact[k].status == VertexStatus::Valid;
    let d = |a: [i64; 2], b: [i64; 2]| (a[0] - b[0]).abs().max((a[1] - b[1]).abs());
    let mut worst = 0i64;
    for j in 0..rows - 1 {
        for i in 0..cols - 1 {
            let corners = [
                j * cols + i,
                j * cols + i + 1,
                (j + 1) * cols + i,
                (j + 1) * cols + i + 1,
            ];
            if !corners.iter().all(|&k| valid(k)) {
                continue;
            }
            for &k in &corners {
                worst = worst.max(d(
                    [mesh[k].x as i64, mesh[k].y as i64],
                    [exact[k].x as i64, exact[k].y as i64],
                ));
            }
            let mean = |f: fn(&Vertex) -> i32| {
                (corners.iter().map(|&k| f(&mesh[k]) as i64).sum::<i64>() + 2).div_euclid(4)
            };
            let (x, y) = (i as i32 * cell + cell / 2, j as i32 * cell + cell / 2);
            let guess = (exact[corners[0]].y + exact[corners[3]].y) / 2;
            let p = warp
                .solve(x, y, guess)
                .map_err(|e| TestCaseError::fail(format!("centre ({i}, {j}): {e:?}")))?;
            if p.converged && p.in_range {
                worst = worst.max(d([mean(|v| v.x), mean(|v| v.y)], p.src.map(i64::from)));
            }
        }
    }
    Ok(worst)
}

/// The sparse mesh of case `c` against the balanced one (module docs).
fn check(c: Case) -> Result<(), TestCaseError> {
    let Ok(camera) = Camera::new(&c.cam) else {
        return Err(TestCaseError::reject("a camera Camera::new refuses"));
    };
    let samples = motion(&c);
    let mut tl: Timeline<512> = Timeline::new(TimeMap::default());
    for &(t, q) in &samples {
        tl.push(Instant::from_secs_f64(t), Quat::from_f64(q).unwrap())
            .unwrap();
    }
    let i = ((T_FRAME + c.dt) * RATE).round() as usize;
    let qv = Quat::from_f64(qmul(samples[i].1, qexp(c.offset))).unwrap();
    let sparse = mesh(&camera, &tl, qv, c.cell, MeshFit::Sparse)?;
    let balanced = mesh(&camera, &tl, qv, c.cell, MeshFit::Balanced)?;
    let exact = mesh(&camera, &tl, qv, c.cell, MeshFit::Exact)?;
    // Within 1/16 px of the frame edge (the exact vertex; validity is decided before
    // the balancing moves a vertex) either fit may fall on either side.
    let (w, h) = (
        (camera.width() as i32) << 16,
        (camera.height() as i32) << 16,
    );
    let near_edge = |v: &Vertex| {
        let m = 1 << 12;
        let half = 1 << 15;
        [(v.x, w), (v.y, h)]
            .iter()
            .any(|&(c, d)| (c + half).abs() < m || (c + half - d).abs() < m)
    };
    for (k, (s, b)) in sparse.iter().zip(&balanced).enumerate() {
        if near_edge(&exact[k]) {
            continue;
        }
        // Which invalid status may differ where the row map nearly folds (one
        // solver stops outside the frame, the other unconverged): validity may not.
        prop_assert_eq!(
            s.status == VertexStatus::Valid,
            b.status == VertexStatus::Valid,
            "vertex {}: {:?} ({}, {}) against {:?} ({}, {}), exact {:?} ({}, {})",
            k,
            s.status,
            s.x as f64 / 65_536.0,
            s.y as f64 / 65_536.0,
            b.status,
            b.x as f64 / 65_536.0,
            b.y as f64 / 65_536.0,
            exact[k].status,
            exact[k].x as f64 / 65_536.0,
            exact[k].y as f64 / 65_536.0
        );
    }
    let warp = FrameWarp::new(&camera, Instant::from_secs_f64(T_FRAME), qv, &tl);
    let grid = MeshGrid::covering(&camera, c.cell).unwrap();
    let e_sparse = worst_error(&warp, grid, &sparse, &exact)?;
    let e_balanced = worst_error(&warp, grid, &balanced, &exact)?;
    prop_assert!(
        e_sparse <= e_balanced + TOLERANCE,
        "sparse mesh off the exact mapping by {} px, the balanced one by {} px",
        e_sparse as f64 / 65_536.0,
        e_balanced as f64 / 65_536.0
    );
    Ok(())
}

proptest! {
    // 256 cases (about 1 s in the test profile), or PROPTEST_CASES; a camera Camera::new
    // refuses is rejected.
    #![proptest_config(ProptestConfig {
        max_global_rejects: 1024,
        ..ProptestConfig::default()
    })]

    #[test]
    fn the_sparse_mesh_stays_with_the_balanced_one(c in case(false)) {
        check(c)?;
    }

    #[test]
    fn the_sparse_mesh_stays_with_the_balanced_one_with_a_lens(c in case(true)) {
        check(c)?;
    }
}

/// The case of the module docs: the row through the principal point of a lens camera
/// (0.25 px off before the neighbouring windows were asked).
#[test]
fn a_lens_row_through_the_principal_point() {
    let cam = CameraConfig {
        width: 1069,
        height: 650,
        fx: 841.6770278761998,
        fy: 799.5931764823897,
        cx: 563.2074698309167,
        cy: 324.5,
        readout_time: 0.0,
        direction: ReadoutDirection::TopToBottom,
        distortion: [0.026189378658195796, -0.042624884337396675],
        frame_period: None,
    };
    let c = Case {
        cam,
        axis: [-0.5355892700316247, 0.6142008953315715, -0.5795700078514131],
        rate: 0.6274492843049168,
        shake_axis: [0.8216824136629557, -0.5699456211578604, 0.0],
        shake: 0.18288278528102492,
        shake_hz: 8.601547197069538,
        dt: 0.01568424505683494,
        offset: [0.0, -0.00407732433796634, 0.0],
        cell: 16,
    };
    if let Err(e) = check(c) {
        panic!("{e}");
    }
}
