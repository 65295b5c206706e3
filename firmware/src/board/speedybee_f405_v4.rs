//! SpeedyBee F405 V4 flight controller: STM32F405RGT6 (Cortex-M4F, 168 MHz, 1 MiB flash,
//! 128 KiB SRAM + 64 KiB CCM), an ICM-42688-P on SPI1, 8 MHz crystal.
//!
//! The pin map is Betaflight's unified target for this board
//! (`configs/SPEEDYBEEF405V4/config.h` in the betaflight/config repository, manufacturer
//! id SPBE): `GYRO_1_SPI_INSTANCE SPI1`, `SPI1_SCK_PIN PA5`, `SPI1_SDI_PIN PA6`,
//! `SPI1_SDO_PIN PA7`, `GYRO_1_CS_PIN PA4`, `GYRO_1_EXTI_PIN PC4`, `SYSTEM_HSE_MHZ 8`,
//! `GYRO_1_ALIGN CW90_DEG`, `UART1_TX_PIN PA9`, `UART4_RX_PIN PA1`, `LED0_PIN PC13`.
//!
//! gyrowarp's use of the pads (everything else on the board is left alone):
//!
//! | signal | pin | pad | peripheral |
//! | --- | --- | --- | --- |
//! | IMU SCK / MISO / MOSI | PA5 / PA6 / PA7 | on board | SPI1, mode 3, 8 MHz |
//! | IMU chip select | PA4 | on board | GPIO, active low |
//! | IMU INT1 (FIFO watermark) | PC4 | on board | EXTI4, rising edge |
//! | camera VSYNC in | PA1 | R4 (UART4 RX) | TIM2_CH2 input capture (AF1), rising edge |
//! | warp tables out | PA9 | T1 (UART1 TX) | USART1 TX, 8N1 at [`TABLE_BAUD`] |
//! | status LED | PC13 | on board | GPIO |
//!
//! VSYNC is timestamped by TIM2's input capture, which latches the free-running 32-bit
//! µs counter in hardware on the edge (no interrupt latency in the stamp); the same
//! counter is the board's µs timer for everything else, extended past its 71.6-minute
//! wrap by the Stabilizer. UART4 and UART1 must not be assigned to anything else
//! (in Betaflight they are MSP and a spare port).
//!
//! Memory map: boards/speedybee-f405-v4/memory.x.

/// Board name, as in `boards/` and the `board-*` feature.
pub const NAME: &str = "speedybee-f405-v4";
/// The processor.
pub const CORE: &str = "Cortex-M4F (STM32F405RGT6)";
/// HSE crystal, Hz (`SYSTEM_HSE_MHZ 8`).
pub const HSE_HZ: u32 = 8_000_000;
/// System clock, Hz: the F405's maximum; APB1 runs at 42 MHz, its timers at 84 MHz.
pub const SYSCLK_HZ: u32 = 168_000_000;
/// APB1 clock, Hz (its maximum); its timers, TIM2 among them, run at twice that, 84 MHz.
pub const PCLK1_HZ: u32 = 42_000_000;
/// APB2 clock, Hz (its maximum; USART1 and SPI1 are on it).
pub const PCLK2_HZ: u32 = 84_000_000;
/// TIM2's counter clock, Hz: 84 MHz / prescaler 84 = 1 MHz, the µs timer.
pub const TIMER_HZ: u32 = 1_000_000;
/// SPI1 clock for the ICM-42688-P, Hz (the chip takes up to 24 MHz).
pub const IMU_SPI_HZ: u32 = 8_000_000;
/// USART1 baud rate of the warp-table stream: 2 Mbaud = 200 kB/s, ten times what a
/// 640 × 480 GWMT table of 64-px cells at 30 fps needs (11 × 9 vertices ≈ 850 B/frame).
pub const TABLE_BAUD: u32 = 2_000_000;
/// Independent watchdog period, ms: the main loop feeds it every pass; a frame's table
/// is built and sent in a few ms, so 250 ms is a hang, not a slow frame.
pub const WATCHDOG_MS: u32 = 250;

/// The camera and the IMU → camera calibration the firmware is built with:
/// `boards/speedybee-f405-v4/model.rs`, which `gyrowarp firmware-model` writes from the
/// model.toml beside it (camera.toml's schema). The fitted model becomes the firmware's
/// calibration by replacing that model.toml with the one `gyrowarp lab fit --out` writes,
/// regenerating model.rs and rebuilding; the host tool checks and converts the values
/// (the core's `Camera::new`, `Calibration::new`, `TimeMap::from_f64`), so the target
/// runs no parser, and holds the calibration and clock map as fixed-point constants (only
/// the camera's `Camera::new` runs at start-up).
pub mod model {
    include!(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/boards/speedybee-f405-v4/model.rs"
    ));
}
