//! (tests) A 1 kHz IMU on a shared simulated clock, for the handler's and the loop's
//! tests.

use gyrowarp_core::imu::drivers::{Error, FifoSample};
use gyrowarp_core::imu::{AccelRange, GyroRange, RawSample};
use gyrowarp_core::pipeline::FifoRead;
use gyrowarp_core::time::Instant;
use std::cell::Cell;
use std::rc::Rc;

/// Turns slowly about camera z (1 °/s), one sample per ms from t = 0 on its own clock,
/// which is the simulated µs clock `clock`; a read hands out what accumulated since the
/// last one (32 at most, like the board's buffer), except read number `fail_at`
/// (0-based), which fails on the bus.
pub struct FakeImu {
    /// The next sample's time, µs.
    pub next_us: i64,
    /// The simulated time, µs.
    pub clock: Rc<Cell<u32>>,
    /// The read that fails.
    pub fail_at: Option<u32>,
    /// Reads so far.
    pub reads: u32,
}

impl FakeImu {
    /// An IMU whose first sample is at 0 and whose reads all succeed.
    pub fn new(clock: Rc<Cell<u32>>) -> Self {
        Self {
            next_us: 0,
            clock,
            fail_at: None,
            reads: 0,
        }
    }
}

impl FifoRead for FakeImu {
    type BusError = ();
    fn read_fifo(
        &mut self,
        _: &mut [u8],
        sink: &mut dyn FnMut(FifoSample),
    ) -> Result<usize, Error<()>> {
        let read = self.reads;
        self.reads += 1;
        if self.fail_at == Some(read) {
            return Err(Error::Bus(()));
        }
        let now = i64::from(self.clock.get());
        let mut n = 0;
        while self.next_us <= now && n < 32 {
            sink(FifoSample {
                raw: RawSample {
                    t: Instant::from_micros(self.next_us),
                    gyro: [0, 0, 131], // 1 °/s at ±250 °/s
                    accel: [0, -8192, 0],
                    gyro_range: GyroRange::Dps250,
                    accel_range: AccelRange::G4,
                },
                fsync: None,
            });
            self.next_us += 1000;
            n += 1;
        }
        Ok(n)
    }
}
