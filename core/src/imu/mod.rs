//! IMU samples, their calibration into camera axes (and the inverse of the gyro's
//! low-pass, [`lowpass`]), and the drivers that read them
//! from the sensor ([`drivers`]).

pub mod calibration;
pub mod drivers;
pub mod lowpass;
pub mod sample;

pub use calibration::{Calibration, CalibrationBits, CalibrationConfig, CalibrationError, ImuAxes};
pub use lowpass::{LowpassError, LowpassInverse};
pub use sample::{AccelRange, GyroRange, ImuSample, RawSample};
