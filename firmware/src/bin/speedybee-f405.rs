//! gyrowarp on the SpeedyBee F405 V4 flight controller (pin map and clocks:
//! src/board/speedybee_f405_v4.rs): the ICM-42688-P's FIFO over SPI1, the camera's VSYNC
//! captured by TIM2, one GWMT warp table per frame out over USART1, defmt over RTT, the
//! independent watchdog.
//!
//! The IMU is interrupt-driven, everything else runs in one main loop:
//! - INT1 (FIFO watermark, PC4 = EXTI4) runs the `EXTI4` handler, which reads the FIFO
//!   over SPI1 and pushes the stamped samples into the IMU spsc queue
//!   (`gyrowarp_firmware::imu_irq::ImuIrq::on_interrupt`, the producer side); if the
//!   handler has been silent for 12 ms the main loop pends it (a lost pulse);
//! - VSYNC is latched in hardware by TIM2's input capture (the µs counter at the edge),
//!   so the stamp carries no software latency; the loop moves it into the VSYNC queue;
//! - the Stabilizer (consumer side) drains both queues and, when a frame's table is
//!   ready (or its fallback is due), it is streamed out row by row, the handler
//!   preempting it whenever INT1 fires.
//!
//! The handler and the loop share TIM2, the INT1 pin and the handler's state (driver,
//! FIFO buffer, producer) through one critical-section `Mutex<RefCell<..>>`; the queue
//! is a `'static` from `cortex_m::singleton!`. The one `unsafe` is the NVIC unmask of
//! EXTI4 (see its SAFETY comment, and firmware/Cargo.toml for why not RTIC).
//!
//! The loop itself is `gyrowarp_firmware::frame_loop` (host-tested) and the handler's
//! body `gyrowarp_firmware::imu_irq` (host-tested); this file wires the peripherals to
//! them.
#![no_std]
#![no_main]
// The crate's lints say `deny(unsafe_code)` (not forbid) for this one block: every
// `unsafe` must be allowed by name and explained.
#![deny(clippy::undocumented_unsafe_blocks)]

use defmt_rtt as _;
use panic_probe as _;

use gyrowarp_core::camera::Camera;
use gyrowarp_core::fusion::{FusionParams, Mahony, MahonyParams, RestParams};
use gyrowarp_core::imu::drivers::icm42688::{Config as ImuConfig, FsyncEdge, Icm42688, Ready};
use gyrowarp_core::imu::drivers::SpiInterface;
use gyrowarp_core::pipeline::{
    model_id, start_imu, ImuInput, ImuLink, Stabilizer, StabilizerConfig, WarpSource,
};
use gyrowarp_firmware::board::current as board;
use gyrowarp_firmware::frame_loop::{FrameLoop, Hardware};
use gyrowarp_firmware::imu_irq::ImuIrq;
use heapless::spsc::Queue;

use core::cell::RefCell;
use critical_section::Mutex;
use embedded_hal_bus::spi::{ExclusiveDevice, NoDelay};
use stm32f4xx_hal::gpio::{Edge, ExtiPin, Input, Output, PinState, PA4, PC4};
use stm32f4xx_hal::pac::{self, interrupt, Interrupt, NVIC};
use stm32f4xx_hal::prelude::*;
use stm32f4xx_hal::rcc::Config as RccConfig;
use stm32f4xx_hal::serial::Tx;
use stm32f4xx_hal::spi::{Mode, Phase, Polarity, Spi};
use stm32f4xx_hal::timer::Timer;
use stm32f4xx_hal::watchdog::IndependentWatchdog;

/// Orientations in the timeline: 64 ms at 1 kHz (a frame's readout and the wait for its
/// last row fit well inside).
const TIMELINE: usize = 64;
/// Strips per frame.
const STRIPS: usize = 16;
/// Mesh cell of the GWMT tables, px.
const MESH_CELL: u16 = 64;
/// A defmt status line every this many frames.
const STATUS_EVERY: u32 = 300;
/// IMU queue capacity (one slot stays free): 63 samples, 63 ms at 1 kHz; the handler
/// queues at most 32 (`fifo_in::BATCH`) per run.
const IMU_QUEUE: usize = 64;
/// The queue from the IMU handler to the main loop.
type ImuQueue = Queue<ImuInput, IMU_QUEUE>;

/// The ICM-42688-P driver, Ready, on SPI1 with a GPIO chip select.
type Imu = Icm42688<SpiInterface<ExclusiveDevice<Spi<pac::SPI1>, PA4<Output>, NoDelay>>, Ready>;

/// What the EXTI4 handler and the main loop share.
struct Shared {
    /// The µs timer (both stamp with it); channel 2 captures VSYNC (the loop's).
    tim2: pac::TIM2,
    /// The IMU's INT1 (its EXTI4 pending flag, cleared by the handler).
    int1: PC4<Input>,
    /// The handler's state: driver, FIFO buffer, the IMU queue's producer.
    irq: ImuIrq<'static, Imu>,
}

/// Filled once by `main` before EXTI4 is unmasked; only ever borrowed inside
/// `critical_section::with`. A reference to a `cortex_m::singleton!` rather than the
/// value itself: `None` is then all zeros and the static stays in .bss (an
/// `Option<Shared>` would put its 648 bytes in .data, i.e. in flash too).
static SHARED: Mutex<RefCell<Option<&'static mut Shared>>> = Mutex::new(RefCell::new(None));

/// INT1 (FIFO watermark), or a pend by the main loop: the FIFO into the IMU queue.
#[interrupt]
fn EXTI4() {
    critical_section::with(|cs| {
        if let Some(s) = SHARED.borrow_ref_mut(cs).as_deref_mut() {
            // Cleared first: an edge during the read pends the handler again.
            s.int1.clear_interrupt_pending_bit();
            let now = s.tim2.cnt().read().bits();
            s.irq.on_interrupt(now);
        }
    });
}

#[cortex_m_rt::entry]
fn main() -> ! {
    let (Some(dp), Some(cp)) = (pac::Peripherals::take(), cortex_m::Peripherals::take()) else {
        defmt::panic!("peripherals taken twice");
    };
    let mut rcc = dp.RCC.freeze(
        RccConfig::hse(board::HSE_HZ.Hz())
            .sysclk(board::SYSCLK_HZ.Hz())
            .pclk1(board::PCLK1_HZ.Hz())
            .pclk2(board::PCLK2_HZ.Hz()),
    );
    let mut syscfg = dp.SYSCFG.constrain(&mut rcc);
    let mut exti = dp.EXTI;
    let gpioa = dp.GPIOA.split(&mut rcc);
    let gpioc = dp.GPIOC.split(&mut rcc);

    // The watchdog first: a hang during start-up resets the board too.
    let mut watchdog = IndependentWatchdog::new(dp.IWDG);
    watchdog.start(board::WATCHDOG_MS.millis());

    // TIM2: free-running 32-bit µs counter, channel 2 captures VSYNC on PA1 (AF1). The
    // HAL's Timer enables and resets TIM2's clock; the PAC programs the capture.
    let tim2 = Timer::new(dp.TIM2, &mut rcc).release();
    let _vsync_pin = gpioa.pa1.into_alternate::<1>();
    // Prescaler: the APB1 timer clock (84 MHz with the clocks above) divided down to
    // 1 MHz; refuse a clock tree that does not divide evenly.
    let timclk = rcc.clocks.timclk1().raw();
    let psc = timclk / board::TIMER_HZ;
    if psc == 0 || psc > 1 << 16 || psc * board::TIMER_HZ != timclk {
        defmt::panic!("TIM2 clock {} Hz gives no 1 MHz count", timclk);
    }
    tim2.psc().write(|w| w.psc().set((psc - 1) as u16));
    // Count the full 32 bits: 0 … 2³² − 1 µs, then wrap (71.6 min; the Stabilizer extends
    // it). An ARR of 0 would hold the counter.
    tim2.arr().write(|w| w.arr().set(u32::MAX));
    tim2.ccmr1_input().modify(|_, w| w.cc2s().ti2());
    tim2.ccer()
        .modify(|_, w| w.cc2p().clear_bit().cc2np().clear_bit().cc2e().set_bit());
    tim2.egr().write(|w| w.ug().set_bit()); // load the prescaler
    tim2.cr1().modify(|_, w| w.cen().set_bit());

    // Warp tables out: USART1 TX on PA9.
    let Ok(tx) = dp.USART1.tx(gpioa.pa9, board::TABLE_BAUD.bps(), &mut rcc) else {
        defmt::panic!("USART1 refused {} baud", board::TABLE_BAUD);
    };

    // The IMU: SPI1 mode 3 on PA5/PA6/PA7, chip select PA4, INT1 on PC4 (EXTI4).
    let spi = dp.SPI1.spi(
        (Some(gpioa.pa5), Some(gpioa.pa6), Some(gpioa.pa7)),
        Mode {
            polarity: Polarity::IdleHigh,
            phase: Phase::CaptureOnSecondTransition,
        },
        board::IMU_SPI_HZ.Hz(),
        &mut rcc,
    );
    let cs = gpioa.pa4.into_push_pull_output_in_state(PinState::High);
    let mut delay = cp.SYST.delay(&rcc.clocks);
    // A GPIO chip select cannot fail on this HAL (its error type is Infallible).
    let Ok(spi) = ExclusiveDevice::new_no_delay(spi, cs);
    let mut int1 = gpioc.pc4.into_pull_down_input();
    int1.make_interrupt_source(&mut syscfg);
    int1.trigger_on_edge(&mut exti, Edge::Rising);
    int1.enable_interrupt(&mut exti);

    let mut link = ImuLink::new();
    let imu_config = ImuConfig {
        // INT1 every 4 samples (4 ms at 1 kHz, a third of imu_irq::POLL_US, so the
        // interrupt drives the reads); the FSYNC pin is not wired on this board.
        watermark_packets: 4,
        fsync: None::<FsyncEdge>,
        ..ImuConfig::default()
    };
    let imu: Option<Imu> = start_imu(spi, imu_config, &mut delay, link.faults_mut()).ok();
    if imu.is_some() {
        defmt::info!("ICM-42688-P ready: {}", imu_config);
    }

    // The camera, the IMU → camera calibration (axes, mounting rotation, gyro errors and
    // low-pass), the VSYNC → IMU clock map and the frame period: the model the firmware
    // is built with (boards/speedybee-f405-v4/model.toml and the frame rate, written
    // into model.rs by `gyrowarp firmware-model`, which has checked them with the same
    // Camera::new).
    let Ok(camera) = Camera::new(&board::model::CAMERA) else {
        defmt::panic!("camera refused");
    };
    let (gyro_range, accel_range) = imu_config.sample_ranges();
    let cfg = StabilizerConfig {
        gyro_range,
        accel_range,
        calibration: board::model::CALIBRATION,
        time_map: board::model::TIME_MAP,
        frame_period_us: board::model::FRAME_PERIOD_US,
        ..StabilizerConfig::default()
    };
    // Mahony with the rest-bias estimator, as its own type: only its code is linked
    // (the run-time choice AnyFilter would link all four filters).
    let params = FusionParams {
        rest: Some(RestParams::default()),
        ..FusionParams::default()
    };
    let mahony = Mahony::new(params, MahonyParams::default().into());
    let mut stabilizer =
        match Stabilizer::<TIMELINE, STRIPS, Mahony>::with_filter(cfg, camera, mahony) {
            Ok(s) => s,
            Err(e) => defmt::panic!("pipeline refused: {}", e),
        };

    // The IMU queue: 'static, its producer moves into the handler's state.
    let Some(imu_queue) = cortex_m::singleton!(: ImuQueue = Queue::new()) else {
        defmt::panic!("IMU queue taken twice");
    };
    let (imu_tx, imu_rx) = imu_queue.split();
    let mut vsync_queue: Queue<u32, 4> = Queue::new();
    let mut lp = FrameLoop::new(imu_rx, vsync_queue.split(), MESH_CELL);
    let shared = Shared {
        tim2,
        int1,
        irq: ImuIrq::new(imu, link, imu_tx),
    };
    let Some(shared) = cortex_m::singleton!(: Shared = shared) else {
        defmt::panic!("shared state taken twice");
    };
    critical_section::with(|cs| SHARED.borrow_ref_mut(cs).replace(shared));
    // SAFETY: `NVIC::unmask` is unsafe because unmasking can break a critical section
    // that relies on this line being masked. There is none: the critical sections in
    // this program, ours and the libraries' (`critical_section::with` through cortex-m's
    // single-core implementation, `cortex_m::interrupt::free`), mask every interrupt
    // through PRIMASK, and nothing masks an NVIC line to guard data. The `EXTI4` handler
    // exists (above: the vector is not the default handler), and everything it touches
    // (TIM2, INT1, driver, buffer, producer) is in `SHARED`, filled just above and only
    // borrowed inside `critical_section::with`, so the handler and the loop never hold
    // it at the same time. The queue's producer (the handler's) and consumer (the
    // loop's) are the two halves of one spsc split, each used by one side only.
    #[allow(unsafe_code)]
    unsafe {
        NVIC::unmask(Interrupt::EXTI4);
    }
    let mut hw = Board { tx };
    // The model's CRC-32 over the numbers in flash: `gyrowarp firmware-model` prints the
    // same for the model.toml it wrote them from.
    let model = &board::model::CAMERA;
    defmt::info!(
        "gyrowarp on {}: {} x {} px, {} strips, GWMT {}-px cells on USART1, model {=u32:#010x}",
        board::NAME,
        model.width,
        model.height,
        STRIPS,
        MESH_CELL,
        model_id(
            model,
            &board::model::CALIBRATION,
            &board::model::TIME_MAP,
            board::model::FRAME_PERIOD_US
        )
    );
    let mut sent = 0u32;
    loop {
        watchdog.feed();
        let Some(frame) = lp.step(&mut hw, &mut stabilizer) else {
            continue;
        };
        match frame.result {
            Ok(crc) if frame.source != WarpSource::Fresh => defmt::warn!(
                "frame {}: fallback {} sent (crc {=u32:#010x})",
                frame.frame,
                frame.source,
                crc
            ),
            Ok(crc) => defmt::trace!("frame {} sent (crc {=u32:#010x})", frame.frame, crc),
            Err(e) => defmt::error!("frame {}: table not sent: {}", frame.frame, e),
        }
        sent = sent.wrapping_add(1);
        if sent.is_multiple_of(STATUS_EVERY) {
            let link = critical_section::with(|cs| {
                SHARED
                    .borrow_ref(cs)
                    .as_deref()
                    .map(|s| *s.irq.link().faults())
            })
            .unwrap_or_default();
            defmt::info!(
                "{} frames; faults {}; link {}",
                sent,
                stabilizer.faults(),
                link
            );
        }
    }
}

/// What the main loop uses ([`Hardware`]): the table link, and TIM2 and the handler's
/// run time through [`SHARED`].
struct Board {
    /// The table link.
    tx: Tx<pac::USART1>,
}

/// Runs `f` on the shared state (always there once `main` has filled it).
fn with_shared<R>(f: impl FnOnce(&mut Shared) -> R) -> Option<R> {
    critical_section::with(|cs| SHARED.borrow_ref_mut(cs).as_deref_mut().map(f))
}

impl Hardware for Board {
    type TxError = stm32f4xx_hal::serial::Error;

    fn now_us(&self) -> u32 {
        with_shared(|s| s.tim2.cnt().read().bits()).unwrap_or(0)
    }

    fn take_vsync(&mut self) -> Option<u32> {
        with_shared(|s| {
            let sr = s.tim2.sr().read();
            if !sr.cc2if().bit_is_set() {
                return None;
            }
            // Reading CCR2 clears CC2IF; CC2OF means a VSYNC was overwritten unread (the
            // Stabilizer then counts a missing VSYNC from the interval).
            let t = s.tim2.ccr2().read().bits();
            if sr.cc2of().bit_is_set() {
                s.tim2.sr().modify(|_, w| w.cc2of().clear_bit());
                defmt::warn!("VSYNC capture overrun");
            }
            Some(t)
        })
        .flatten()
    }

    fn imu_last_read(&self) -> Option<u32> {
        with_shared(|s| s.irq.last_read()).flatten()
    }

    fn pend_imu(&mut self) {
        NVIC::pend(Interrupt::EXTI4);
    }

    fn send(&mut self, bytes: &[u8]) -> Result<(), Self::TxError> {
        self.tx.bwrite_all(bytes)
    }
}
