//! FIFO packets into the [`Stabilizer`]: what a board's IMU data-ready handler does
//! (the producer side of the spsc queue), free of hardware so that it is tested on the
//! host.
//!
//! ```text
//! INT1 (data ready) ─▶ ImuLink::on_data_ready(timer_us) ─read_fifo─▶ FifoSample batch
//!     ─stamp─▶ ImuInput::Sample(RawReading { timer_us, .. }) ─spsc─▶ Stabilizer::drain
//!     FSYNC-tagged sample ─▶ VSYNC timer reading ─spsc─▶ Stabilizer::frame_start
//!     Bus(e) ─▶ ImuInput::BusError      FifoOverflow ─▶ ImuInput::FifoOverflow
//! ```
//!
//! Stamping: the ICM-42688-P stamps its FIFO packets on its own clock; the Stabilizer
//! wants readings of the board's 32-bit µs timer. A batch is read at timer reading
//! `read_us` and its newest sample was taken just before (the read follows the watermark
//! interrupt), so sample i gets
//!
//! ```text
//! timer_us_i = read_us − (t_newest − t_i)        (t on the FIFO clock, µs)
//! ```
//!
//! — the spacing of the samples is the IMU's own, only the batch's anchor carries the
//! read latency. Stamps are kept strictly increasing across batches (a later batch whose
//! read came early is moved to 1 µs after the previous sample) so that the filter never
//! rejects a sample for the latency jitter. The FSYNC tag (camera VSYNC wired to the
//! IMU's FSYNC pin) gives the frame start on the same scale: `timer_us_i − d`.
//!
//! Faults: a bus error or a FIFO overflow is passed on as an [`ImuInput`] (the Stabilizer
//! counts and logs it); a wrong WHO_AM_I or a bus error at start-up is counted here
//! ([`LinkFaults`]) and leaves the board without an IMU: the Stabilizer then sees no
//! samples, declares the IMU stalled and sends the identity (no correction).
//!
//! [`Stabilizer`]: super::Stabilizer

use embedded_hal::delay::DelayNs;
use embedded_hal::spi::SpiDevice;
use heapless::spsc::Producer;

use super::{ImuInput, RawReading};
use crate::imu::drivers::icm42688::{Config, Icm42688, Ready};
use crate::imu::drivers::{Error, FifoSample, Interface, SpiInterface};

/// Samples read per data-ready event at most (the FIFO buffer holds this many 16-byte
/// packets; the rest stays in the FIFO for the next event).
pub const BATCH: usize = 32;
/// Bytes of the FIFO read buffer: [`BATCH`] packets 3 (16 bytes each).
pub const FIFO_BUF: usize = BATCH * 16;

/// Faults the glue itself counts (the Stabilizer counts the rest).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct LinkFaults {
    /// Start-ups that read a wrong WHO_AM_I (wrong chip, chip select, dead bus).
    pub who_am_i: u32,
    /// Start-ups that failed on the bus.
    pub init_bus_errors: u32,
    /// Inputs dropped because the queue to the main loop was full.
    pub queue_full: u32,
}

/// Anything that reads FIFO samples: the ICM-42688-P driver in its Ready state, or a
/// test's stand-in.
pub trait FifoRead {
    /// The bus error.
    type BusError;
    /// Reads what the FIFO holds into `buf`, handing each sample to `sink`.
    fn read_fifo(
        &mut self,
        buf: &mut [u8],
        sink: &mut dyn FnMut(FifoSample),
    ) -> Result<usize, Error<Self::BusError>>;
}

impl<I: Interface> FifoRead for Icm42688<I, Ready> {
    type BusError = I::Error;
    fn read_fifo(
        &mut self,
        buf: &mut [u8],
        sink: &mut dyn FnMut(FifoSample),
    ) -> Result<usize, Error<I::Error>> {
        Icm42688::read_fifo(self, buf, sink)
    }
}

/// Starts the ICM-42688-P on `spi` with `config`. On failure the fault is counted and
/// logged and the bus is handed back (the board runs on without an IMU: identity tables).
pub fn start_imu<SPI: SpiDevice, D: DelayNs>(
    spi: SPI,
    config: Config,
    delay: &mut D,
    faults: &mut LinkFaults,
) -> Result<Icm42688<SpiInterface<SPI>, Ready>, SPI> {
    match Icm42688::new_spi(spi).init(config, delay) {
        Ok(imu) => Ok(imu),
        Err(failed) => {
            match failed.error {
                Error::WhoAmI(v) => {
                    faults.who_am_i = faults.who_am_i.saturating_add(1);
                    warn!(
                        "IMU WHO_AM_I read {=u8:#04x}, not 0x47: no IMU, identity warp",
                        v
                    );
                }
                _ => {
                    faults.init_bus_errors = faults.init_bus_errors.saturating_add(1);
                    warn!("IMU start-up failed on the bus: no IMU, identity warp");
                }
            }
            Err(failed.device.destroy())
        }
    }
}

/// The IMU side of the link: stamps FIFO batches onto the µs timer and queues them.
#[derive(Debug, Clone, Default)]
pub struct ImuLink {
    /// The stamp of the newest sample queued so far.
    last_us: Option<u32>,
    faults: LinkFaults,
}

impl ImuLink {
    /// A link that has queued nothing yet.
    pub const fn new() -> Self {
        Self {
            last_us: None,
            faults: LinkFaults {
                who_am_i: 0,
                init_bus_errors: 0,
                queue_full: 0,
            },
        }
    }

    /// The faults counted here (start-up faults included when passed to [`start_imu`]
    /// through [`Self::faults_mut`]).
    pub fn faults(&self) -> &LinkFaults {
        &self.faults
    }

    /// The counters, for [`start_imu`].
    pub fn faults_mut(&mut self) -> &mut LinkFaults {
        &mut self.faults
    }

    /// The data-ready handler: reads the FIFO at timer reading `read_us`, queues every
    /// sample (and a frame start for an FSYNC-tagged one, when `vsync` is given) or the
    /// fault. Returns the number of samples queued.
    pub fn on_data_ready<R: FifoRead>(
        &mut self,
        imu: &mut R,
        read_us: u32,
        buf: &mut [u8],
        samples: &mut Producer<'_, ImuInput>,
        mut vsync: Option<&mut Producer<'_, u32>>,
    ) -> usize {
        let mut batch: heapless::Vec<FifoSample, BATCH> = heapless::Vec::new();
        let limit = buf.len().min(FIFO_BUF);
        let read = match buf.get_mut(..limit) {
            Some(b) => imu.read_fifo(b, &mut |s| {
                // The buffer holds at most BATCH packets: the Vec cannot overflow.
                let _ = batch.push(s);
            }),
            None => Ok(0),
        };
        let fault = match read {
            Ok(_) => None,
            Err(Error::FifoOverflow) => Some(ImuInput::FifoOverflow),
            Err(_) => Some(ImuInput::BusError),
        };
        if let Some(f) = fault {
            self.enqueue(samples, f);
            return 0;
        }
        let Some(newest) = batch.last().map(|s| s.raw.t) else {
            return 0;
        };
        let mut queued = 0;
        for s in &batch {
            // Age of sample i in the batch, µs (≥ 0: FIFO order is time order; clamped
            // so that a corrupt timestamp cannot throw the stamp across the timer).
            let age = ((newest - s.raw.t).nanos() / 1000).clamp(0, 1_000_000) as u32;
            let mut us = read_us.wrapping_sub(age);
            if let Some(last) = self.last_us {
                if (us.wrapping_sub(last) as i32) <= 0 {
                    us = last.wrapping_add(1);
                }
            }
            self.last_us = Some(us);
            if let (Some(d), Some(v)) = (s.fsync, vsync.as_deref_mut()) {
                let d_us = (d.nanos() / 1000).clamp(0, 1_000_000) as u32;
                if v.enqueue(us.wrapping_sub(d_us)).is_err() {
                    self.faults.queue_full = self.faults.queue_full.saturating_add(1);
                }
            }
            let r = RawReading {
                timer_us: us,
                gyro: s.raw.gyro,
                accel: s.raw.accel,
            };
            if self.enqueue(samples, ImuInput::Sample(r)) {
                queued += 1;
            }
        }
        queued
    }

    fn enqueue(&mut self, q: &mut Producer<'_, ImuInput>, i: ImuInput) -> bool {
        let ok = q.enqueue(i).is_ok();
        if !ok {
            self.faults.queue_full = self.faults.queue_full.saturating_add(1);
        }
        ok
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{Camera, CameraConfig};
    use crate::imu::{AccelRange, GyroRange, RawSample};
    use crate::pipeline::{Stabilizer, StabilizerConfig};
    use crate::time::{Duration, Instant};
    use embedded_hal::spi::ErrorKind;
    use heapless::spsc::Queue;

    /// A FIFO that hands out scripted results.
    struct FakeFifo(std::vec::Vec<Result<std::vec::Vec<FifoSample>, Error<ErrorKind>>>);

    impl FifoRead for FakeFifo {
        type BusError = ErrorKind;
        fn read_fifo(
            &mut self,
            _: &mut [u8],
            sink: &mut dyn FnMut(FifoSample),
        ) -> Result<usize, Error<ErrorKind>> {
            let r = self.0.remove(0)?;
            for s in &r {
                sink(*s);
            }
            Ok(r.len())
        }
    }

    fn sample(t_us: i64, fsync_us: Option<i64>) -> FifoSample {
        FifoSample {
            raw: RawSample {
                t: Instant::from_micros(t_us),
                gyro: [0, 0, 131],
                accel: [0, -8192, 0],
                gyro_range: GyroRange::Dps250,
                accel_range: AccelRange::G4,
            },
            fsync: fsync_us.map(Duration::from_micros),
        }
    }

    fn drain(q: &mut heapless::spsc::Consumer<'_, ImuInput>) -> std::vec::Vec<ImuInput> {
        core::iter::from_fn(|| q.dequeue()).collect()
    }

    fn stamps(v: &[ImuInput]) -> std::vec::Vec<u32> {
        v.iter()
            .filter_map(|i| match i {
                ImuInput::Sample(r) => Some(r.timer_us),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn a_batch_is_anchored_at_the_read_and_spaced_by_the_fifo_clock() {
        let mut q: Queue<ImuInput, 16> = Queue::new();
        let mut vq: Queue<u32, 4> = Queue::new();
        let (mut tx, mut rx) = q.split();
        let (mut vtx, mut vrx) = vq.split();
        // Samples 1 ms apart on the FIFO clock, the FSYNC edge 300 µs before the second
        // one; the first batch is read 500 µs before the µs timer wraps.
        let mut fifo = FakeFifo(vec![
            Ok(vec![
                sample(7_000, None),
                sample(8_000, Some(300)),
                sample(9_000, None),
            ]),
            Ok(vec![sample(10_000, None), sample(11_000, None)]),
        ]);
        let mut link = ImuLink::new();
        let mut buf = [0u8; FIFO_BUF];
        let n = link.on_data_ready(&mut fifo, u32::MAX - 500, &mut buf, &mut tx, Some(&mut vtx));
        assert_eq!(n, 3);
        assert_eq!(
            stamps(&drain(&mut rx)),
            [u32::MAX - 2500, u32::MAX - 1500, u32::MAX - 500]
        );
        assert_eq!(vrx.dequeue(), Some(u32::MAX - 1800));
        // Read 800 µs after the previous read, where the FIFO clock says 2000: the first
        // sample would be stamped 300 − 1000 = −700 µs, before the last stamp (−500), so
        // it moves to 1 µs after it; the newest keeps the read's stamp.
        let n = link.on_data_ready(&mut fifo, 300, &mut buf, &mut tx, Some(&mut vtx));
        assert_eq!(n, 2);
        assert_eq!(stamps(&drain(&mut rx)), [u32::MAX - 499, 300]);
        assert_eq!(vrx.dequeue(), None);
        assert_eq!(*link.faults(), LinkFaults::default());
    }

    #[test]
    fn bus_errors_and_fifo_overflows_reach_the_stabilizer_and_frames_continue() {
        let mut q: Queue<ImuInput, 64> = Queue::new();
        let (mut tx, mut rx) = q.split();
        let mut fifo = FakeFifo(vec![
            Err(Error::Bus(ErrorKind::Other)),
            Err(Error::FifoOverflow),
        ]);
        let mut link = ImuLink::new();
        let mut buf = [0u8; FIFO_BUF];
        assert_eq!(link.on_data_ready(&mut fifo, 0, &mut buf, &mut tx, None), 0);
        assert_eq!(
            link.on_data_ready(&mut fifo, 10, &mut buf, &mut tx, None),
            0
        );
        let got = drain(&mut rx);
        assert_eq!(got, [ImuInput::BusError, ImuInput::FifoOverflow]);
        let mut s = stabilizer();
        for i in got {
            s.push_imu(i);
        }
        assert_eq!(s.faults().bus_errors, 1);
        assert_eq!(s.faults().fifo_overflows, 1);
    }

    #[test]
    fn a_full_queue_is_counted_not_blocked_on() {
        let mut q: Queue<ImuInput, 2> = Queue::new(); // holds one
        let (mut tx, _rx) = q.split();
        let mut fifo = FakeFifo(vec![Ok(vec![sample(0, None), sample(1000, None)])]);
        let mut link = ImuLink::new();
        let mut buf = [0u8; FIFO_BUF];
        assert_eq!(
            link.on_data_ready(&mut fifo, 5000, &mut buf, &mut tx, None),
            1
        );
        assert_eq!(link.faults().queue_full, 1);
    }

    fn stabilizer() -> Stabilizer<64, 4> {
        let mut c = CameraConfig::pinhole(320, 240, 250.0, 250.0, 159.5, 119.5);
        c.readout_time = 0.01;
        let cfg = StabilizerConfig {
            gyro_range: GyroRange::Dps250,
            accel_range: AccelRange::G4,
            ..StabilizerConfig::default()
        };
        Stabilizer::new(cfg, Camera::new(&c).unwrap()).unwrap()
    }
}
