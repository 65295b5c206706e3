//! Fixed-point mathematics: Q formats, scalar helpers, vectors, matrices, quaternions.
//!
//! Every quantity in the core has a named Q format ([`q`]). Arithmetic is done on the raw
//! integers with 64-bit intermediates where products need them; every narrowing either
//! is proven not to overflow (the proof is in a comment next to it) or saturates.

pub mod mat3;
pub mod q;
pub mod quat;
pub mod recip;
pub mod trig;
pub mod vec3;
pub mod wide;

pub use mat3::Mat3;
pub use q::{Accel, Gauss, Rate, Secs, Q30};
pub use quat::Quat;
pub use vec3::Vec3;
