//! What each effect looks like in the residuals, in words; which motion separates two
//! effects a recording cannot tell apart; and why an effect cannot be observed.
//!
//! The signatures follow REFERENCES.md ("Deciding which effect is missing"), with B the
//! 2 × 3 rotational image-flow matrix at a pixel: a time offset gives B(ω_b − ω_a)δt at
//! every row; the readout B(ω_b y_b − ω_a y_a)δt_r; a gyro bias B b Δt, visible at rest;
//! a focal error scales pitch/yaw flow but not roll flow (a gyro scale error changes roll
//! too); the IMU–camera rotation is the antisymmetric part of ω_vis ≈ M ω_gyro, the gyro
//! scale its diagonal, the cross-axis terms its symmetric off-diagonal; distortion
//! ≈ k₁ r² Δx, zero at the centre; clock drift an offset growing with time; a low-pass
//! an offset at low frequency but with falling gain above its corner; translation is
//! depth-dependent and epipolar-consistent.

use super::params::LabEffect;

/// The physical signature of an effect in the residuals, in words.
pub fn signature(e: LabEffect) -> &'static str {
    match e {
        LabEffect::GyroBias => {
            "grows with the time between the two frames, the same over the image, and shows even at rest: gyro bias"
        }
        LabEffect::TimeOffset => {
            "grows with the change of angular rate between the frames (angular acceleration), the same at every row: time offset"
        }
        LabEffect::ReadoutTime => {
            "grows with angular rate × image row: rolling-shutter readout"
        }
        LabEffect::FocalLength => {
            "scales the image motion of pitch and yaw (not roll), most for large rotations: focal length"
        }
        LabEffect::PrincipalPoint => {
            "moves the centre the image turns about, grows with the rotation: principal point"
        }
        LabEffect::Distortion => {
            "zero at the image centre, growing with radius³ as features cross the image: radial distortion"
        }
        LabEffect::ImuRotation => {
            "the image turns about a slightly different axis than the gyro says (antisymmetric part of ω_vis ≈ M ω_gyro): IMU–camera rotation"
        }
        LabEffect::GyroScale => {
            "proportional to the rotation angle about each axis, roll included (diagonal of ω_vis ≈ M ω_gyro): gyro scale"
        }
        LabEffect::GyroCrossAxis => {
            "rotation about one axis leaks into another (symmetric off-diagonal of ω_vis ≈ M ω_gyro): gyro cross-axis coupling"
        }
        LabEffect::ClockDrift => {
            "a time offset that grows along the recording: clock drift"
        }
        LabEffect::GyroLowpass => {
            "a lag that grows with the frequency of the motion, with falling gain above its corner (vibration): gyro low-pass"
        }
        LabEffect::GSensitivity => {
            "follows the specific force (tilt against gravity, acceleration), not the rate: gyro g-sensitivity"
        }
        LabEffect::ImuAxes => {
            "the image moves about entirely different axes than the gyro says: IMU axis mapping"
        }
        LabEffect::Translation => {
            "depends on the depth of each feature and points along epipolar lines: camera translation (parallax), outside the rotation model"
        }
    }
}

/// The motion (or data) that separates two effects whose projected signatures are
/// nearly parallel in a recording.
pub fn separated_by(a: LabEffect, b: LabEffect) -> &'static str {
    use crate::simulate::effects::Effect::*;
    let key = if a <= b { (a, b) } else { (b, a) };
    match key {
        (TimeOffset, GyroLowpass) => {
            "vibration above the low-pass corner 1/(2πτ): there a low-pass loses gain and its phase departs from a pure delay"
        }
        (TimeOffset, ReadoutTime) => {
            "fast rotation seen by tracks over the full height of the frame: a readout delay grows with the image row, an offset does not"
        }
        (ReadoutTime, GyroLowpass) => {
            "tracks over the full height of the frame and vibration above the low-pass corner: the readout grows with the row, the low-pass with frequency"
        }
        (FocalLength, GyroScale) => {
            "rotation about the optical axis (roll): a focal error leaves roll image motion unchanged, a gyro scale error does not"
        }
        (GyroBias, ClockDrift) => {
            "a rest period and a longer recording: a bias drifts even at rest, a clock drift grows with time and shows only where the camera turns"
        }
        (GyroBias, GSensitivity) => {
            "tilting the camera or accelerating: the g-term follows the specific force, a bias does not"
        }
        (PrincipalPoint, ImuRotation) => {
            "large rotations seen over a wide field of view: a principal-point shift and an IMU tilt differ only in second-order perspective terms"
        }
        (FocalLength, Distortion) => {
            "features near the image corners: distortion grows with r³, a focal error with r"
        }
        (GyroScale, GyroCrossAxis) | (ImuRotation, GyroCrossAxis) | (ImuRotation, GyroScale) => {
            "rotation about each axis in turn: a rotation couples axes antisymmetrically, cross-axis terms symmetrically, scale not at all"
        }
        (TimeOffset, ClockDrift) => {
            "a longer recording: a drift grows with time, an offset does not"
        }
        (GyroBias, TimeOffset) => {
            "changes of rate in both directions: an offset follows the angular acceleration, a bias is constant"
        }
        _ => {
            "motion that excites the two differently: rotation about other axes, at other rates, or features in other parts of the image"
        }
    }
}

/// Facts of a recording that decide what it can show.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Facts {
    /// Video duration, s.
    pub duration: f64,
    /// Inlier pairs.
    pub pairs: usize,
    /// Whether the IMU log has an accelerometer.
    pub has_accel: bool,
    /// RMS rotation between the two frames of a pair, rad.
    pub rms_rotation: f64,
    /// Largest normalised radius of a track (1 = the image corner).
    pub max_radius: f64,
    /// Fraction of the image rows that hold tracks (in 20 bands).
    pub row_coverage: f64,
    /// RMS angular rate, rad/s.
    pub rms_rate: f64,
    /// RMS rate of the motion above 10 Hz, rad/s.
    pub rms_rate_hf: f64,
    /// RMS change of the angular rate between the two frames of a pair, rad/s.
    pub rms_rate_change: f64,
    /// RMS variation of the specific force, m/s² (0 without accelerometer).
    pub specific_force_rms: f64,
}

/// Why an effect with 1σ uncertainty above its realistic size cannot be observed in a
/// recording with these facts.
pub fn unobservable_reason(e: LabEffect, f: &Facts) -> String {
    match e {
        LabEffect::GSensitivity if !f.has_accel => {
            "the IMU log has no accelerometer columns (ax, ay, az), and the g-term is the gyro's response to the specific force".into()
        }
        LabEffect::GSensitivity => format!(
            "the specific force hardly changes ({:.2} m/s² rms): tilt the camera or accelerate, so that the g-term differs from a bias",
            f.specific_force_rms
        ),
        LabEffect::Distortion => format!(
            "the tracks reach only {:.0} % of the way to the image corner, where radial distortion k1 r² is still small: features near the edges are needed",
            100.0 * f.max_radius
        ),
        LabEffect::ClockDrift => format!(
            "the recording is {:.1} s long: a drift is an offset growing with time, and needs a longer recording with rotation throughout",
            f.duration
        ),
        LabEffect::GyroLowpass => format!(
            "the motion has little vibration ({:.3} rad/s rms above 10 Hz): a low-pass shows where the motion is fast compared with its time constant",
            f.rms_rate_hf
        ),
        LabEffect::TimeOffset => format!(
            "the angular rate changes by only {:.3} rad/s rms between paired frames: an offset shows only where the rate changes",
            f.rms_rate_change
        ),
        LabEffect::ReadoutTime => format!(
            "the tracks cover {:.0} % of the rows and the rate is {:.3} rad/s rms: the readout needs motion seen by tracks over the full height",
            100.0 * f.row_coverage, f.rms_rate
        ),
        LabEffect::FocalLength
        | LabEffect::PrincipalPoint
        | LabEffect::GyroScale
        | LabEffect::ImuRotation
        | LabEffect::GyroCrossAxis => format!(
            "the camera turns by only {:.2}° rms between paired frames: these effects grow with the rotation, so larger rotations (about every axis) are needed",
            f.rms_rotation.to_degrees()
        ),
        LabEffect::GyroBias => format!(
            "only {} inlier pairs: too few tracks to measure the drift",
            f.pairs
        ),
        LabEffect::ImuAxes | LabEffect::Translation => "it is not a continuous effect".into(),
    }
}
