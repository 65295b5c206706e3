//! The IMU interrupt's state and body, free of hardware so that it runs on the host.
//!
//! ```text
//! INT1 edge (EXTI4) ─▶ handler: clear the EXTI flag, read the µs timer
//!     ─▶ ImuIrq::on_interrupt(now) ─▶ ImuLink::on_data_ready ─read_fifo─▶ stamp
//!     ─▶ Producer<ImuInput> ═spsc═▶ Consumer (main loop) ─▶ Stabilizer::drain
//! ```
//!
//! The board's `EXTI4` handler owns an [`ImuIrq`] (behind a critical-section mutex) and
//! does nothing but clear the line's pending flag, read the timer and call
//! [`ImuIrq::on_interrupt`]. The main loop never touches the IMU: it only consumes the
//! queue, and if the handler has not run for [`POLL_US`] (a lost INT1 pulse must not
//! stall the IMU) it pends the interrupt itself, so the FIFO is still read in one place.

use gyrowarp_core::pipeline::fifo_in::FIFO_BUF;
use gyrowarp_core::pipeline::{FifoRead, ImuInput, ImuLink};
use heapless::spsc::Producer;

/// The IMU handler runs at least this often, µs: the main loop pends it when INT1 has
/// been silent this long. The board's watermark (4 samples at 1 kHz) raises INT1 every
/// 4 ms, so 12 ms is three missed pulses: INT1 drives the reads and the fallback only
/// covers a lost one. The FIFO (2 KiB, 16-byte packets: 128 samples) holds far more than
/// 12 ms, so a late read loses nothing.
pub const POLL_US: u32 = 12_000;

/// Whether the handler is due for a fallback run: it never ran, or its last read (at
/// timer reading `last_read`) is at least [`POLL_US`] before `now`. The difference is
/// taken signed, so a read that happened just after `now` was sampled (the handler
/// preempting the caller between the two readings) counts as recent, not as 71 minutes
/// ago.
pub fn read_due(last_read: Option<u32>, now: u32) -> bool {
    last_read.is_none_or(|t| now.wrapping_sub(t) as i32 >= POLL_US as i32)
}

/// What the IMU interrupt owns: the driver (if the IMU started), the link that stamps
/// and counts, the FIFO buffer and the queue's producer.
pub struct ImuIrq<'q, R> {
    imu: Option<R>,
    link: ImuLink,
    buf: [u8; FIFO_BUF],
    tx: Producer<'q, ImuInput>,
    last_read: Option<u32>,
}

impl<'q, R: FifoRead> ImuIrq<'q, R> {
    /// The handler's state: `imu` is `None` when the start-up failed (the handler then
    /// reads nothing and the Stabilizer sends the identity); `link` carries the start-up
    /// faults.
    pub fn new(imu: Option<R>, link: ImuLink, tx: Producer<'q, ImuInput>) -> Self {
        Self {
            imu,
            link,
            buf: [0; FIFO_BUF],
            tx,
            last_read: None,
        }
    }

    /// The handler's body, at timer reading `now_us`: reads the FIFO and queues its
    /// stamped samples (or the fault). Returns the number of samples queued.
    pub fn on_interrupt(&mut self, now_us: u32) -> usize {
        self.last_read = Some(now_us);
        let Some(imu) = self.imu.as_mut() else {
            return 0;
        };
        self.link
            .on_data_ready(imu, now_us, &mut self.buf, &mut self.tx, None)
    }

    /// The timer reading of the last run, `None` before the first.
    pub fn last_read(&self) -> Option<u32> {
        self.last_read
    }

    /// The link (its fault counters).
    pub fn link(&self) -> &ImuLink {
        &self.link
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fake_imu::FakeImu;
    use heapless::spsc::Queue;
    use std::cell::Cell;
    use std::rc::Rc;

    fn stamps(q: &mut heapless::spsc::Consumer<'_, ImuInput>) -> Vec<Result<u32, ImuInput>> {
        core::iter::from_fn(|| q.dequeue())
            .map(|i| match i {
                ImuInput::Sample(r) => Ok(r.timer_us),
                other => Err(other),
            })
            .collect()
    }

    #[test]
    fn each_interrupt_reads_the_fifo_into_the_queue_stamped_at_the_read() {
        let mut q: Queue<ImuInput, 16> = Queue::new();
        let (tx, mut rx) = q.split();
        let clock = Rc::new(Cell::new(2_000));
        let imu = FakeImu {
            fail_at: Some(1),
            ..FakeImu::new(clock.clone())
        };
        let mut irq = ImuIrq::new(Some(imu), ImuLink::new(), tx);
        assert_eq!(irq.last_read(), None);
        // Samples at 0, 1, 2 ms on the IMU's clock, read at timer 10 000 µs.
        assert_eq!(irq.on_interrupt(10_000), 3);
        assert_eq!(stamps(&mut rx), [Ok(8_000), Ok(9_000), Ok(10_000)]);
        // A bus error goes to the Stabilizer as an input; the next edge reads on.
        clock.set(4_000);
        assert_eq!(irq.on_interrupt(11_000), 0);
        assert_eq!(irq.on_interrupt(12_100), 2);
        assert_eq!(
            stamps(&mut rx),
            [Err(ImuInput::BusError), Ok(11_100), Ok(12_100)]
        );
        assert_eq!(irq.last_read(), Some(12_100));
        assert_eq!(*irq.link().faults(), Default::default());
    }

    #[test]
    fn without_an_imu_the_handler_only_records_its_run() {
        let mut q: Queue<ImuInput, 4> = Queue::new();
        let (tx, mut rx) = q.split();
        let mut irq: ImuIrq<'_, FakeImu> = ImuIrq::new(None, ImuLink::new(), tx);
        assert_eq!(irq.on_interrupt(77), 0);
        assert_eq!(irq.last_read(), Some(77));
        assert_eq!(rx.dequeue(), None);
    }

    #[test]
    fn a_full_queue_is_counted_and_the_handler_does_not_block() {
        let mut q: Queue<ImuInput, 3> = Queue::new(); // holds two
        let (tx, _rx) = q.split();
        let imu = FakeImu::new(Rc::new(Cell::new(2_000)));
        let mut irq = ImuIrq::new(Some(imu), ImuLink::new(), tx);
        assert_eq!(irq.on_interrupt(5_000), 2);
        assert_eq!(irq.link().faults().queue_full, 1);
    }

    #[test]
    fn the_fallback_is_due_after_poll_us_and_not_for_a_read_just_after_now() {
        assert!(read_due(None, 0));
        assert!(!read_due(Some(1_000), 1_000 + POLL_US - 1));
        assert!(read_due(Some(1_000), 1_000 + POLL_US));
        // Across the timer's wrap.
        assert!(!read_due(Some(u32::MAX - 100), 100));
        assert!(read_due(Some(u32::MAX - 100), POLL_US));
        // The handler ran after `now` was read: recent, not due.
        assert!(!read_due(Some(2_000), 1_990));
    }
}
