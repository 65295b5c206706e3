//! The board's main loop, one pass at a time, over a [`Hardware`] trait so that it runs
//! on the host in tests (the board binary implements the trait with its peripherals).
//!
//! ```text
//! step(): produce ─▶ Stabilizer::drain ─▶ Stabilizer::service(now) ─▶ stream_gwmt ─▶ send
//!   produce: VSYNC capture ─▶ VSYNC queue
//!            INT1 flag (or POLL_US elapsed) ─▶ ImuLink::on_data_ready ─▶ IMU queue
//! ```
//!
//! A table goes out in chunks (a few dozen bytes each, see [`stream_gwmt`]) and the
//! producer side runs again before every chunk: a table in flight delays a VSYNC or an
//! IMU read by one chunk's transmission at most, never by the whole table.

use gyrowarp_core::camera::Camera;
use gyrowarp_core::fusion::OrientationFilter;
use gyrowarp_core::pipeline::fifo_in::FIFO_BUF;
use gyrowarp_core::pipeline::{
    stream_gwmt, FifoRead, ImuInput, ImuLink, Stabilizer, StreamError, WarpSource,
};
use heapless::spsc::{Consumer, Producer};

/// The IMU is read at least this often even without an INT1 edge, µs (a missed edge
/// must not stall the IMU).
pub const POLL_US: u32 = 5_000;

/// What the loop needs from the board.
pub trait Hardware {
    /// The IMU driver (Ready).
    type Imu: FifoRead;
    /// The table link's error.
    type TxError;
    /// The free-running 32-bit µs timer.
    fn now_us(&self) -> u32;
    /// The timer value latched by the last VSYNC edge, once per edge.
    fn take_vsync(&mut self) -> Option<u32>;
    /// Whether INT1 fired since the last call (clears the flag).
    fn take_imu_int(&mut self) -> bool;
    /// The IMU, if it started.
    fn imu(&mut self) -> Option<&mut Self::Imu>;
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

/// The loop's state: the IMU link, both queues, the FIFO buffer and the table grid.
pub struct FrameLoop<'q> {
    link: ImuLink,
    buf: [u8; FIFO_BUF],
    last_read: Option<u32>,
    imu_tx: Producer<'q, ImuInput>,
    imu_rx: Consumer<'q, ImuInput>,
    vsync_tx: Producer<'q, u32>,
    vsync_rx: Consumer<'q, u32>,
    camera: Camera,
    cell: u16,
}

impl<'q> FrameLoop<'q> {
    /// A loop over the split queues, sending tables of `cell`-px cells for `camera`.
    pub fn new(
        link: ImuLink,
        (imu_tx, imu_rx): (Producer<'q, ImuInput>, Consumer<'q, ImuInput>),
        (vsync_tx, vsync_rx): (Producer<'q, u32>, Consumer<'q, u32>),
        camera: Camera,
        cell: u16,
    ) -> Self {
        Self {
            link,
            buf: [0; FIFO_BUF],
            last_read: None,
            imu_tx,
            imu_rx,
            vsync_tx,
            vsync_rx,
            camera,
            cell,
        }
    }

    /// The IMU link (its fault counters).
    pub fn link(&self) -> &ImuLink {
        &self.link
    }

    /// One pass: produce, drain, and send the frame that finished, if any.
    pub fn step<H: Hardware, F: OrientationFilter, const T: usize, const S: usize>(
        &mut self,
        hw: &mut H,
        stabilizer: &mut Stabilizer<T, S, F>,
    ) -> Option<Sent> {
        produce(
            hw,
            &mut self.link,
            &mut self.buf,
            &mut self.last_read,
            &mut self.imu_tx,
            &mut self.vsync_tx,
        );
        stabilizer.drain(&mut self.imu_rx, &mut self.vsync_rx);
        let frame = stabilizer.service(hw.now_us())?;
        let (link, buf, last_read) = (&mut self.link, &mut self.buf, &mut self.last_read);
        let (imu_tx, vsync_tx) = (&mut self.imu_tx, &mut self.vsync_tx);
        let result = stream_gwmt(
            &self.camera,
            frame.table,
            frame.frame,
            frame.t_frame,
            self.cell,
            |bytes: &[u8]| {
                produce(hw, link, buf, last_read, imu_tx, vsync_tx);
                hw.send(bytes).map_err(|_| ())
            },
        );
        Some(Sent {
            frame: frame.frame,
            source: frame.source,
            result,
        })
    }
}

/// The producer side: the VSYNC capture into its queue, the IMU FIFO into the other
/// when INT1 fired or [`POLL_US`] has passed since the last read.
fn produce<H: Hardware>(
    hw: &mut H,
    link: &mut ImuLink,
    buf: &mut [u8],
    last_read: &mut Option<u32>,
    imu_tx: &mut Producer<'_, ImuInput>,
    vsync_tx: &mut Producer<'_, u32>,
) {
    if let Some(t) = hw.take_vsync() {
        // A full VSYNC queue drops this edge; the Stabilizer counts it as missing.
        let _ = vsync_tx.enqueue(t);
    }
    let now = hw.now_us();
    let due = last_read.is_none_or(|t| now.wrapping_sub(t) >= POLL_US);
    if hw.take_imu_int() || due {
        if let Some(imu) = hw.imu() {
            link.on_data_ready(imu, now, buf, imu_tx, None);
        }
        *last_read = Some(now);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::cell::Cell;
    use gyrowarp_core::camera::CameraConfig;
    use gyrowarp_core::imu::drivers::{Error, FifoSample};
    use gyrowarp_core::imu::{AccelRange, GyroRange, RawSample};
    use gyrowarp_core::pipeline::StabilizerConfig;
    use gyrowarp_core::time::Instant;
    use gyrowarp_core::warp::wire::{Packet, Repr};
    use heapless::spsc::Queue;

    /// A 1 kHz IMU turning slowly about camera z, delivering what accumulated since the
    /// last read (its FIFO clock is the simulated time itself).
    struct FakeImu {
        next_us: i64,
        now: i64,
    }

    impl FifoRead for FakeImu {
        type BusError = ();
        fn read_fifo(
            &mut self,
            _: &mut [u8],
            sink: &mut dyn FnMut(FifoSample),
        ) -> Result<usize, Error<()>> {
            let mut n = 0;
            while self.next_us <= self.now && n < 32 {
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

    /// Simulated time advances 100 µs per timer read and 5 µs per byte sent; VSYNC every
    /// 33 333 µs; every byte sent is kept, and the IMU reads made while a table was in
    /// flight are counted.
    struct FakeBoard {
        now: Cell<u32>,
        next_vsync: u32,
        imu: Option<FakeImu>,
        out: Vec<u8>,
        sending: bool,
        reads_while_sending: u32,
    }

    impl Hardware for FakeBoard {
        type Imu = FakeImu;
        type TxError = ();
        fn now_us(&self) -> u32 {
            let t = self.now.get().wrapping_add(100);
            self.now.set(t);
            t
        }
        fn take_vsync(&mut self) -> Option<u32> {
            let now = self.now.get();
            (now >= self.next_vsync).then(|| {
                let v = self.next_vsync;
                self.next_vsync += 33_333;
                v
            })
        }
        fn take_imu_int(&mut self) -> bool {
            // INT1 on a watermark of 8 samples.
            let now = self.now.get() as i64;
            self.imu.as_ref().is_some_and(|i| i.next_us + 7_000 <= now)
        }
        fn imu(&mut self) -> Option<&mut FakeImu> {
            let now = self.now.get() as i64;
            let sending = self.sending;
            let imu = self.imu.as_mut()?;
            imu.now = now;
            self.reads_while_sending += u32::from(sending);
            Some(imu)
        }
        fn send(&mut self, bytes: &[u8]) -> Result<(), ()> {
            // 2 Mbaud, 10 bits a byte: 5 µs per byte on the wire.
            self.sending = true;
            self.now.set(self.now.get() + 5 * bytes.len() as u32);
            self.out.extend_from_slice(bytes);
            Ok(())
        }
    }

    fn camera() -> Camera {
        let mut c = CameraConfig::pinhole(320, 240, 250.0, 250.0, 159.5, 119.5);
        c.readout_time = 0.01;
        Camera::new(&c).unwrap()
    }

    /// Runs the loop for `us` of simulated time; returns the frames sent and the board.
    fn run(imu: Option<FakeImu>, us: u32) -> (Vec<Sent>, FakeBoard) {
        let mut iq: Queue<ImuInput, 64> = Queue::new();
        let mut vq: Queue<u32, 4> = Queue::new();
        let mut lp = FrameLoop::new(ImuLink::new(), iq.split(), vq.split(), camera(), 32);
        let cfg = StabilizerConfig {
            gyro_range: GyroRange::Dps250,
            accel_range: AccelRange::G4,
            ..StabilizerConfig::default()
        };
        let mut s: Stabilizer<64, 4> = Stabilizer::new(cfg, camera()).unwrap();
        let mut hw = FakeBoard {
            now: Cell::new(0),
            next_vsync: 50_000,
            imu,
            out: Vec::new(),
            sending: false,
            reads_while_sending: 0,
        };
        let mut sent = Vec::new();
        while hw.now.get() < us {
            hw.sending = false;
            sent.extend(lp.step(&mut hw, &mut s));
        }
        assert_eq!(*lp.link().faults(), Default::default());
        (sent, hw)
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
        let (sent, hw) = run(Some(FakeImu { next_us: 0, now: 0 }), 400_000);
        // VSYNCs at 50 ms + k·33.3 ms up to 400 ms: 11, all but possibly the last sent.
        assert!(sent.len() >= 10, "{sent:?}");
        for (k, s) in sent.iter().enumerate() {
            assert_eq!(s.frame, k as u32);
            assert_eq!(s.source, WarpSource::Fresh, "{s:?}");
        }
        let t = tables(&hw.out);
        assert_eq!(t.len(), sent.len());
        for ((r, _), s) in t.iter().zip(&sent) {
            assert_eq!(r.frame, s.frame);
            assert_eq!(r.t_first.nanos(), (50_000 + 33_333 * s.frame as i64) * 1000);
        }
        assert!(hw.reads_while_sending > 0);
    }

    #[test]
    fn without_an_imu_the_tables_are_the_identity() {
        // The start-up failed (e.g. a wrong WHO_AM_I): no samples, the stall timeout
        // answers every frame with the identity, and the wire carries exactly that —
        // every vertex's source is its own output pixel.
        let (sent, hw) = run(None, 200_000);
        assert!(sent.len() >= 4, "{sent:?}");
        assert!(sent.iter().all(|s| s.source == WarpSource::Identity));
        for (r, v) in tables(&hw.out) {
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
}
