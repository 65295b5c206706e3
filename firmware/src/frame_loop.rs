//! The board's main loop, one pass at a time, over a [`Hardware`] trait so that it runs
//! on the host in tests (the board binary implements the trait with its peripherals).
//!
//! ```text
//! EXTI4 (INT1) handler: ImuIrq::on_interrupt ─▶ IMU queue         (crate::imu_irq)
//! step(): produce ─▶ Stabilizer::drain ─▶ Stabilizer::service(now) ─▶ stream_gwmt ─▶ send
//!   produce: VSYNC capture ─▶ VSYNC queue
//!            handler silent for POLL_US ─▶ pend it (the fallback for a lost INT1 pulse)
//! ```
//!
//! The IMU is read by its interrupt handler, which preempts the loop wherever it is —
//! while a table goes out too. A table goes out in chunks (a few dozen bytes each, see
//! [`stream_gwmt`]) and the producer side runs again before every chunk: a table in
//! flight delays a VSYNC or the fallback by one chunk's transmission at most, never by
//! the whole table.

use gyrowarp_core::fusion::OrientationFilter;
use gyrowarp_core::pipeline::{stream_gwmt, ImuInput, Stabilizer, StreamError, WarpSource};
use heapless::spsc::{Consumer, Producer};

use crate::imu_irq::read_due;

/// What the loop needs from the board.
pub trait Hardware {
    /// The table link's error.
    type TxError;
    /// The free-running 32-bit µs timer.
    fn now_us(&self) -> u32;
    /// The timer value latched by the last VSYNC edge, once per edge.
    fn take_vsync(&mut self) -> Option<u32>;
    /// The timer reading at the IMU handler's last run ([`ImuIrq::last_read`]), `None`
    /// before the first.
    ///
    /// [`ImuIrq::last_read`]: crate::imu_irq::ImuIrq::last_read
    fn imu_last_read(&self) -> Option<u32>;
    /// Makes the IMU handler run as if INT1 had fired (pends its interrupt).
    fn pend_imu(&mut self);
    /// Sends bytes of a table to the warper.
    fn send(&mut self, bytes: &[u8]) -> Result<(), Self::TxError>;
}

/// A frame whose table went out (or failed to).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sent {
    /// The frame number.
    pub frame: u32,
    /// Where its table came from.
    pub source: WarpSource,
    /// The table's CRC-32, or the reason it did not go out whole.
    pub result: Result<u32, StreamError<()>>,
}

/// The loop's state: the consumer of the IMU queue (its producer is the IMU handler's,
/// [`ImuIrq`](crate::imu_irq::ImuIrq)), the VSYNC queue and the table grid's cell.
pub struct FrameLoop<'q> {
    imu_rx: Consumer<'q, ImuInput>,
    vsync_tx: Producer<'q, u32>,
    vsync_rx: Consumer<'q, u32>,
    cell: u16,
}

impl<'q> FrameLoop<'q> {
    /// A loop over the IMU queue's consumer and the split VSYNC queue, sending tables of
    /// `cell`-px cells over the Stabilizer's camera: a fresh frame's exact vertices, a
    /// fallback's strips ([`FrameOutput::mesh`](gyrowarp_core::pipeline::FrameOutput::mesh)).
    pub fn new(
        imu_rx: Consumer<'q, ImuInput>,
        (vsync_tx, vsync_rx): (Producer<'q, u32>, Consumer<'q, u32>),
        cell: u16,
    ) -> Self {
        Self {
            imu_rx,
            vsync_tx,
            vsync_rx,
            cell,
        }
    }

    /// One pass: produce, drain, and send the frame that finished, if any.
    pub fn step<H: Hardware, F: OrientationFilter, const T: usize, const S: usize>(
        &mut self,
        hw: &mut H,
        stabilizer: &mut Stabilizer<T, S, F>,
    ) -> Option<Sent> {
        produce(hw, &mut self.vsync_tx);
        stabilizer.drain(&mut self.imu_rx, &mut self.vsync_rx);
        let frame = stabilizer.service(hw.now_us())?;
        let vsync_tx = &mut self.vsync_tx;
        let result = stream_gwmt(frame.mesh(), frame.frame, self.cell, |bytes: &[u8]| {
            produce(hw, vsync_tx);
            hw.send(bytes).map_err(|_| ())
        });
        Some(Sent {
            frame: frame.frame,
            source: frame.source,
            result,
        })
    }
}

/// The producer side left to the loop: the VSYNC capture into its queue, and the IMU
/// handler pended when it has not run for [`POLL_US`](crate::imu_irq::POLL_US).
fn produce<H: Hardware>(hw: &mut H, vsync_tx: &mut Producer<'_, u32>) {
    if let Some(t) = hw.take_vsync() {
        // A full VSYNC queue drops this edge; the Stabilizer counts it as missing.
        let _ = vsync_tx.enqueue(t);
    }
    // `now` first: a handler run between the two readings then looks recent.
    let now = hw.now_us();
    if read_due(hw.imu_last_read(), now) {
        hw.pend_imu();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fake_imu::FakeImu;
    use crate::imu_irq::{ImuIrq, POLL_US};
    use gyrowarp_core::camera::{Camera, CameraConfig};
    use gyrowarp_core::imu::{AccelRange, GyroRange};
    use gyrowarp_core::pipeline::{ImuLink, StabilizerConfig};
    use gyrowarp_core::warp::wire::{Packet, Repr};
    use heapless::spsc::Queue;
    use std::cell::Cell;
    use std::rc::Rc;

    /// Simulated time advances 100 µs per timer read and 5 µs per byte sent; VSYNC every
    /// 33 333 µs; INT1 pulses every 4 ms (a watermark of 4 samples) unless `int1` is off,
    /// and the "interrupt" (the handler's state, [`ImuIrq`]) runs at once on a pulse or
    /// a pend, between any two board calls. Every byte sent is kept.
    struct FakeBoard<'q> {
        now: Rc<Cell<u32>>,
        next_vsync: u32,
        irq: ImuIrq<'q, FakeImu>,
        int1: bool,
        next_int1: u32,
        out: Vec<u8>,
        sending: bool,
        runs_while_sending: u32,
        pends: u32,
    }

    impl FakeBoard<'_> {
        /// The EXTI4 handler, if INT1 pulsed since the last look.
        fn interrupts(&mut self) {
            let now = self.now.get();
            if self.int1 && now >= self.next_int1 {
                self.next_int1 = now + 4_000;
                self.handler();
            }
        }

        fn handler(&mut self) {
            self.runs_while_sending += u32::from(self.sending);
            self.irq.on_interrupt(self.now.get());
        }
    }

    impl Hardware for FakeBoard<'_> {
        type TxError = ();
        fn now_us(&self) -> u32 {
            let t = self.now.get().wrapping_add(100);
            self.now.set(t);
            t
        }
        fn take_vsync(&mut self) -> Option<u32> {
            self.interrupts();
            let now = self.now.get();
            (now >= self.next_vsync).then(|| {
                let v = self.next_vsync;
                self.next_vsync += 33_333;
                v
            })
        }
        fn imu_last_read(&self) -> Option<u32> {
            self.irq.last_read()
        }
        fn pend_imu(&mut self) {
            self.pends += 1;
            self.handler();
        }
        fn send(&mut self, bytes: &[u8]) -> Result<(), ()> {
            // 2 Mbaud, 10 bits a byte: 5 µs per byte on the wire.
            self.sending = true;
            self.now.set(self.now.get() + 5 * bytes.len() as u32);
            self.out.extend_from_slice(bytes);
            self.interrupts();
            Ok(())
        }
    }

    /// What a run left: the frames sent, the bytes on the wire, the handler's runs while
    /// a table went out, and the fallback pends.
    struct Run {
        sent: Vec<Sent>,
        out: Vec<u8>,
        runs_while_sending: u32,
        pends: u32,
    }

    fn camera() -> Camera {
        let mut c = CameraConfig::pinhole(320, 240, 250.0, 250.0, 159.5, 119.5);
        c.readout_time = 0.01;
        Camera::new(&c).unwrap()
    }

    /// Runs the loop for `us` of simulated time, with an IMU or without, with INT1
    /// pulses or with every one lost.
    fn run(with_imu: bool, int1: bool, us: u32) -> Run {
        let clock = Rc::new(Cell::new(0));
        let imu = with_imu.then(|| FakeImu::new(clock.clone()));
        let mut iq: Queue<ImuInput, 64> = Queue::new();
        let mut vq: Queue<u32, 4> = Queue::new();
        let (imu_tx, imu_rx) = iq.split();
        let mut lp = FrameLoop::new(imu_rx, vq.split(), 32);
        let cfg = StabilizerConfig {
            gyro_range: GyroRange::Dps250,
            accel_range: AccelRange::G4,
            ..StabilizerConfig::default()
        };
        let mut s: Stabilizer<64, 4> = Stabilizer::new(cfg, camera()).unwrap();
        let mut hw = FakeBoard {
            now: clock,
            next_vsync: 50_000,
            irq: ImuIrq::new(imu, ImuLink::new(), imu_tx),
            int1,
            next_int1: 4_000,
            out: Vec::new(),
            sending: false,
            runs_while_sending: 0,
            pends: 0,
        };
        let mut sent = Vec::new();
        while hw.now.get() < us {
            hw.sending = false;
            sent.extend(lp.step(&mut hw, &mut s));
        }
        assert_eq!(*hw.irq.link().faults(), Default::default());
        if with_imu {
            assert_eq!(s.faults().imu_stalls, 0, "{:?}", s.faults());
        }
        Run {
            sent,
            out: hw.out,
            runs_while_sending: hw.runs_while_sending,
            pends: hw.pends,
        }
    }

    /// A parsed table: its header and every vertex (source, valid).
    type Table = (Repr, Vec<([i32; 2], bool)>);

    /// Splits the byte stream into GWMT tables and parses each.
    fn tables(bytes: &[u8]) -> Vec<Table> {
        let len = gyrowarp_core::warp::wire::table_len(11, 9).unwrap(); // 320/32+1, 240/32+1
        bytes
            .chunks(len)
            .map(|t| {
                let p = Packet::new_checked(t).unwrap();
                let r = Repr::parse(&p).unwrap();
                let v = (0..r.grid.len()).map(|i| p.vertex(i).unwrap()).collect();
                (r, v)
            })
            .collect()
    }

    #[test]
    fn every_frame_sends_a_valid_table_and_the_imu_is_read_while_it_goes_out() {
        let Run {
            sent,
            out,
            runs_while_sending,
            pends,
        } = run(true, true, 400_000);
        // VSYNCs at 50 ms + k·33.3 ms up to 400 ms: 11, all but possibly the last sent.
        assert!(sent.len() >= 10, "{sent:?}");
        for (k, s) in sent.iter().enumerate() {
            assert_eq!(s.frame, k as u32);
            assert_eq!(s.source, WarpSource::Fresh, "{s:?}");
        }
        let t = tables(&out);
        assert_eq!(t.len(), sent.len());
        for ((r, _), s) in t.iter().zip(&sent) {
            assert_eq!(r.frame, s.frame);
            assert_eq!(r.t_first.nanos(), (50_000 + 33_333 * s.frame as i64) * 1000);
        }
        assert!(runs_while_sending > 0);
        // INT1 drives the reads: the fallback pends the handler only once, at start-up,
        // before the first pulse (a handler that never ran is due).
        assert_eq!(pends, 1);
    }

    #[test]
    fn without_an_imu_the_tables_are_the_identity() {
        // The start-up failed (e.g. a wrong WHO_AM_I): no samples, the stall timeout
        // answers every frame with the identity, and the wire carries exactly that —
        // every vertex's source is its own output pixel.
        let Run { sent, out, .. } = run(false, true, 200_000);
        assert!(sent.len() >= 4, "{sent:?}");
        assert!(sent.iter().all(|s| s.source == WarpSource::Identity));
        for (r, v) in tables(&out) {
            for (i, (src, _)) in v.iter().enumerate() {
                let (col, row) = (i % r.grid.cols as usize, i / r.grid.cols as usize);
                let want = [(col as i32 * 32) << 16, (row as i32 * 32) << 16];
                assert!(
                    (src[0] - want[0]).abs() <= 2 && (src[1] - want[1]).abs() <= 2,
                    "vertex {i}: {src:?} vs {want:?}"
                );
            }
        }
    }

    #[test]
    fn with_every_int1_pulse_lost_the_fallback_reads_the_imu_and_frames_stay_fresh() {
        let Run { sent, pends, .. } = run(true, false, 400_000);
        assert!(sent.len() >= 10, "{sent:?}");
        assert!(
            sent.iter().all(|s| s.source == WarpSource::Fresh),
            "{sent:?}"
        );
        // One pend per POLL_US, give or take a loop pass.
        let want = 400_000 / POLL_US;
        assert!(pends >= want - 1 && pends <= want + 1, "{pends} pends");
    }
}
