//! ICM-42688-P driver against mocked SPI and I²C buses.
//!
//! Register numbers and bit values are restated here from DS-000347 rev 1.7 (register
//! map and descriptions), independently of the driver's own register file, so a wrong
//! constant in the driver fails these tests.

// Register values are spelled field by field, zero fields included.
#![allow(clippy::identity_op)]

mod common;

use common::{flat, i2c_read, i2c_write, spi_read, spi_write, FaultySpi};
use embedded_hal::spi::ErrorKind;
use embedded_hal_mock::eh1::delay::{CheckedDelay, NoopDelay, Transaction as DelayTrans};
use embedded_hal_mock::eh1::i2c::Mock as I2cMock;
use embedded_hal_mock::eh1::spi::{Mock as SpiMock, Transaction as SpiTrans};
use gyrowarp_core::imu::drivers::icm42688::{
    AafBandwidth, Config, FilterOrder, FsyncEdge, Icm42688, Odr, PacketFormat, Ready,
    TimestampResolution, UiBandwidth, UiFilter,
};
use gyrowarp_core::imu::drivers::{Error, FifoSample, SpiInterface};
use gyrowarp_core::imu::{AccelRange, GyroRange};

/// User bank 0.
struct Reg;
#[allow(dead_code)]
impl Reg {
    const DEVICE_CONFIG: u8 = 0x11;
    const INT_CONFIG: u8 = 0x14;
    const FIFO_CONFIG: u8 = 0x16;
    const INT_STATUS: u8 = 0x2D;
    const FIFO_COUNTH: u8 = 0x2E;
    const FIFO_DATA: u8 = 0x30;
    const SIGNAL_PATH_RESET: u8 = 0x4B;
    const INTF_CONFIG0: u8 = 0x4C;
    const PWR_MGMT0: u8 = 0x4E;
    const GYRO_CONFIG0: u8 = 0x4F;
    const ACCEL_CONFIG0: u8 = 0x50;
    const GYRO_CONFIG1: u8 = 0x51;
    const GYRO_ACCEL_CONFIG0: u8 = 0x52;
    const ACCEL_CONFIG1: u8 = 0x53;
    const TMST_CONFIG: u8 = 0x54;
    const FIFO_CONFIG1: u8 = 0x5F;
    const FIFO_CONFIG2: u8 = 0x60;
    const FIFO_CONFIG3: u8 = 0x61;
    const FSYNC_CONFIG: u8 = 0x62;
    const INT_CONFIG1: u8 = 0x64;
    const INT_SOURCE0: u8 = 0x65;
    const WHO_AM_I: u8 = 0x75;
    const REG_BANK_SEL: u8 = 0x76;
}

/// User bank 1.
struct Bank1;
impl Bank1 {
    const GYRO_CONFIG_STATIC2: u8 = 0x0B;
    const GYRO_CONFIG_STATIC3: u8 = 0x0C;
    const GYRO_CONFIG_STATIC4: u8 = 0x0D;
    const GYRO_CONFIG_STATIC5: u8 = 0x0E;
    const INTF_CONFIG5: u8 = 0x7B;
}

/// User bank 2.
struct Bank2;
impl Bank2 {
    const ACCEL_CONFIG_STATIC2: u8 = 0x03;
    const ACCEL_CONFIG_STATIC3: u8 = 0x04;
    const ACCEL_CONFIG_STATIC4: u8 = 0x05;
}

const WHO_AM_I_ICM42688P: u8 = 0x47;
const I2C_ADDR: u8 = 0x68; // 110100X with AP_AD0 = 0

/// Register writes of `init` with `Config::default()`, in order (without the WHO_AM_I
/// read and the final FIFO count read, which the callers add).
fn default_config_writes() -> Vec<(u8, u8)> {
    vec![
        (Reg::INTF_CONFIG0, 0x33),       // big-endian count and data, I²C off
        (Reg::GYRO_CONFIG0, 0x06),       // ±2000 °/s (000), 1 kHz (0110)
        (Reg::ACCEL_CONFIG0, 0x06),      // ±16 g (000), 1 kHz
        (Reg::GYRO_CONFIG1, 0x16),       // reset value: 2nd order UI, DEC2 3rd order
        (Reg::GYRO_ACCEL_CONFIG0, 0x11), // reset value: max(400,ODR)/4 both
        (Reg::ACCEL_CONFIG1, 0x0D),      // reset value
        (Reg::TMST_CONFIG, 0x29),        // reserved bit 5, TMST_RES 16 µs, TMST_EN
        (Reg::FSYNC_CONFIG, 0x00),
        (Reg::FIFO_CONFIG1, 0x6F), // resume partial, WM>=TH, TMST/FSYNC, temp, gyro, accel
        (Reg::FIFO_CONFIG2, 16),   // watermark = 1 packet 3 = 16 bytes
        (Reg::FIFO_CONFIG3, 0),
        (Reg::INT_CONFIG, 0x03),  // INT1 pulsed, push-pull, active high
        (Reg::INT_CONFIG1, 0x00), // INT_ASYNC_RESET cleared
        (Reg::INT_SOURCE0, 0x06), // FIFO threshold + FIFO full to INT1
        (Reg::REG_BANK_SEL, 1),
        (Bank1::GYRO_CONFIG_STATIC2, 0xA0), // AAF and notch on
        (Bank1::GYRO_CONFIG_STATIC3, 13),   // 585 Hz: DELT 13, DELTSQR 170, BITSHIFT 8
        (Bank1::GYRO_CONFIG_STATIC4, 170),
        (Bank1::GYRO_CONFIG_STATIC5, 0x80),
        (Bank1::INTF_CONFIG5, 0x00), // pin 9 = INT2
        (Reg::REG_BANK_SEL, 2),
        (Bank2::ACCEL_CONFIG_STATIC2, 0x30), // reset values: DELT 24 (1163 Hz)
        (Bank2::ACCEL_CONFIG_STATIC3, 0x40),
        (Bank2::ACCEL_CONFIG_STATIC4, 0x62),
        (Reg::REG_BANK_SEL, 0),
        (Reg::FIFO_CONFIG, 0x80), // STOP-on-FULL
        (Reg::PWR_MGMT0, 0x0F),   // gyro and accel low-noise
    ]
}

/// SPI transactions of a successful `init(Config::default())`.
fn spi_init_default() -> Vec<SpiTrans<u8>> {
    spi_init(&default_config_writes())
}

fn spi_init(writes: &[(u8, u8)]) -> Vec<SpiTrans<u8>> {
    let mut t = flat(vec![
        spi_write(Reg::REG_BANK_SEL, 0),
        spi_write(Reg::DEVICE_CONFIG, 0x01), // soft reset
        spi_read(Reg::WHO_AM_I, &[WHO_AM_I_ICM42688P]),
    ]);
    let (before_power, power) = writes.split_at(writes.len() - 1);
    for &(r, v) in before_power {
        t.extend(spi_write(r, v));
    }
    t.extend(spi_write(power[0].0, power[0].1));
    t.extend(spi_write(Reg::SIGNAL_PATH_RESET, 0x02)); // FIFO flush
    t.extend(spi_read(Reg::FIFO_COUNTH, &[0, 0]));
    t
}

fn ready_spi(
    config: Config,
    more: Vec<SpiTrans<u8>>,
) -> Icm42688<SpiInterface<SpiMock<u8>>, Ready> {
    let mut t = spi_init_default();
    assert_eq!(
        config,
        Config::default(),
        "helper only builds the default init"
    );
    t.extend(more);
    Icm42688::new_spi(SpiMock::new(&t))
        .init(config, &mut NoopDelay::new())
        .map_err(|e| e.error)
        .unwrap()
}

/// A packet 3: header, accel, gyro, temperature, timestamp (big endian).
fn packet3(header: u8, accel: [i16; 3], gyro: [i16; 3], temp: i8, stamp: u16) -> Vec<u8> {
    let mut p = vec![header];
    for v in accel.iter().chain(gyro.iter()) {
        p.extend(v.to_be_bytes());
    }
    p.push(temp as u8);
    p.extend(stamp.to_be_bytes());
    assert_eq!(p.len(), 16);
    p
}

/// HEADER_ACCEL | HEADER_GYRO | ODR timestamp (10).
const H_ODR: u8 = 0b0110_1000;
/// HEADER_ACCEL | HEADER_GYRO | FSYNC time (11).
const H_FSYNC: u8 = 0b0110_1100;

fn collect(
    imu: &mut Icm42688<SpiInterface<SpiMock<u8>>, Ready>,
    buf: &mut [u8],
) -> Result<Vec<FifoSample>, Error<ErrorKind>> {
    let mut out = Vec::new();
    let n = imu.read_fifo(buf, |s| out.push(s))?;
    assert_eq!(n, out.len());
    Ok(out)
}

#[test]
fn init_over_spi_writes_the_datasheet_sequence() {
    let mut delay = CheckedDelay::new(&[
        DelayTrans::delay_ms(1),   // after soft reset
        DelayTrans::delay_us(200), // after PWR_MGMT0 turns the sensors on
    ]);
    let imu = Icm42688::new_spi(SpiMock::new(&spi_init_default()))
        .init(Config::default(), &mut delay)
        .map_err(|e| e.error)
        .unwrap();
    assert_eq!(imu.config().odr, Odr::Hz1000);
    imu.destroy().done();
    delay.done();
}

#[test]
fn init_over_i2c_with_fsync_packet4_and_custom_filters() {
    let config = Config {
        odr: Odr::Hz8000,
        gyro_range: GyroRange::Dps1000,
        accel_range: AccelRange::G4,
        gyro_aaf: AafBandwidth::from_delt(21), // 997 Hz
        accel_aaf: None,
        gyro_ui_filter: UiFilter {
            order: FilterOrder::Third,
            bandwidth: UiBandwidth::Div8,
        },
        accel_ui_filter: UiFilter {
            order: FilterOrder::First,
            bandwidth: UiBandwidth::OdrDiv2,
        },
        packet: PacketFormat::Packet4,
        timestamp_resolution: TimestampResolution::Us1,
        fsync: Some(FsyncEdge::Falling),
        watermark_packets: 10,
    };
    let w = |r, v| i2c_write(I2C_ADDR, r, v);
    let t = vec![
        w(Reg::REG_BANK_SEL, 0),
        w(Reg::DEVICE_CONFIG, 0x01),
        i2c_read(I2C_ADDR, Reg::WHO_AM_I, &[WHO_AM_I_ICM42688P]),
        w(Reg::INTF_CONFIG0, 0x32),                    // SPI off on I²C
        w(Reg::GYRO_CONFIG0, 0b001 << 5 | 0b0011),     // ±1000 °/s, 8 kHz
        w(Reg::ACCEL_CONFIG0, 0b010 << 5 | 0b0011),    // ±4 g, 8 kHz
        w(Reg::GYRO_CONFIG1, 0x10 | 0b10 << 2 | 0b10), // 3rd order
        w(Reg::GYRO_ACCEL_CONFIG0, 0 << 4 | 3),        // accel ODR/2, gyro /8
        w(Reg::ACCEL_CONFIG1, 0b00 << 3 | 0b100 | 1),  // 1st order
        w(Reg::TMST_CONFIG, 0x20 | 0x02 | 0x01),       // 1 µs, FSYNC time stamping
        w(Reg::FSYNC_CONFIG, 0x10 | 0x01),             // tag TEMP_OUT LSB, falling edge
        w(Reg::FIFO_CONFIG1, 0x7F),                    // ... plus FIFO_HIRES_EN
        w(Reg::FIFO_CONFIG2, 200),                     // 10 × 20 bytes
        w(Reg::FIFO_CONFIG3, 0),
        w(Reg::INT_CONFIG, 0x03),
        w(Reg::INT_CONFIG1, 0x60), // ODR ≥ 4 kHz: 8 µs pulse, no de-assert time
        w(Reg::INT_SOURCE0, 0x06),
        w(Reg::REG_BANK_SEL, 1),
        w(Bank1::GYRO_CONFIG_STATIC2, 0xA0),
        w(Bank1::GYRO_CONFIG_STATIC3, 21), // 997 Hz: DELT 21, DELTSQR 440, BITSHIFT 6
        w(Bank1::GYRO_CONFIG_STATIC4, (440 & 0xFF) as u8),
        w(Bank1::GYRO_CONFIG_STATIC5, 6 << 4 | (440 >> 8) as u8),
        w(Bank1::INTF_CONFIG5, 0b01 << 1), // pin 9 = FSYNC
        w(Reg::REG_BANK_SEL, 2),
        w(Bank2::ACCEL_CONFIG_STATIC2, 24 << 1 | 1), // ACCEL_AAF_DIS
        w(Reg::REG_BANK_SEL, 0),
        w(Reg::FIFO_CONFIG, 0x80),
        w(Reg::PWR_MGMT0, 0x0F),
        w(Reg::SIGNAL_PATH_RESET, 0x02),
        i2c_read(I2C_ADDR, Reg::FIFO_COUNTH, &[0, 0]),
    ];
    let imu = Icm42688::new_i2c(I2cMock::new(&t), I2C_ADDR)
        .init(config, &mut NoopDelay::new())
        .map_err(|e| e.error)
        .unwrap();
    // Packet 4 is ±2000 °/s / ±16 g whatever FS_SEL says.
    assert_eq!(
        imu.config().sample_ranges(),
        (GyroRange::Dps2000, AccelRange::G16)
    );
    imu.destroy().done();
}

#[test]
fn wrong_who_am_i_hands_the_device_back_and_a_retry_works() {
    let mut t = flat(vec![
        spi_write(Reg::REG_BANK_SEL, 0),
        spi_write(Reg::DEVICE_CONFIG, 0x01),
        spi_read(Reg::WHO_AM_I, &[0x12]), // an ICM-20602 on that chip select
    ]);
    t.extend(spi_init_default());
    let err = Icm42688::new_spi(SpiMock::new(&t))
        .init(Config::default(), &mut NoopDelay::new())
        .unwrap_err();
    assert_eq!(err.error, Error::WhoAmI(0x12));
    let imu = err.device.init(Config::default(), &mut NoopDelay::new());
    imu.map_err(|e| e.error).unwrap().destroy().done();
}

#[test]
fn invalid_config_is_refused_before_any_bus_traffic() {
    let bad = Config {
        watermark_packets: 0,
        ..Config::default()
    };
    let err = Icm42688::new_spi(SpiMock::new(&[]))
        .init(bad, &mut NoopDelay::new())
        .unwrap_err();
    assert_eq!(err.error, Error::InvalidConfig);
    err.device.destroy().done();
}

#[test]
fn spi_errors_propagate_from_init_and_from_fifo_reads() {
    // Fail the WHO_AM_I read (third transaction).
    let t = flat(vec![
        spi_write(Reg::REG_BANK_SEL, 0),
        spi_write(Reg::DEVICE_CONFIG, 0x01),
    ]);
    let err = Icm42688::new_spi(FaultySpi::new(&t, 2))
        .init(Config::default(), &mut NoopDelay::new())
        .unwrap_err();
    assert_eq!(err.error, Error::Bus(ErrorKind::Other));
    err.device.destroy().done();

    // Ready, then the FIFO data burst fails after the status read.
    let mut t = spi_init_default();
    t.extend(spi_read(Reg::INT_STATUS, &[0x00, 0x00, 16]));
    // bank select, reset, WHO_AM_I; the configuration writes; flush and count.
    let n_init = 3 + default_config_writes().len() + 2;
    let mut imu = Icm42688::new_spi(FaultySpi::new(&t, n_init + 1))
        .init(Config::default(), &mut NoopDelay::new())
        .map_err(|e| e.error)
        .unwrap();
    let mut buf = [0u8; 64];
    assert_eq!(
        imu.read_fifo(&mut buf, |_| panic!("no sample expected")),
        Err(Error::Bus(ErrorKind::Other))
    );
    imu.destroy().done();
}

#[test]
fn fifo_read_parses_packets_and_extends_timestamps() {
    let mut fifo = Vec::new();
    // 1 kHz at 16 µs per count: 62.5 counts per sample, so the chip's stamps alternate.
    fifo.extend(packet3(H_ODR, [0, 0, 2048], [100, -100, 16], 10, 1000));
    fifo.extend(packet3(H_ODR, [1, 2, 2049], [101, -101, 17], 10, 1062));
    fifo.extend(packet3(H_ODR, [2, 4, 2050], [102, -102, 18], 10, 1125));
    let more = flat(vec![
        spi_read(Reg::INT_STATUS, &[0x00, 0x00, 48]),
        spi_read(Reg::FIFO_DATA, &fifo),
    ]);
    let mut imu = ready_spi(Config::default(), more);
    let mut buf = [0u8; 64];
    let s = collect(&mut imu, &mut buf).unwrap();
    assert_eq!(s.len(), 3);
    let ns: Vec<i64> = s.iter().map(|x| x.raw.t.nanos()).collect();
    assert_eq!(ns, vec![16_000_000, 16_992_000, 18_000_000]);
    assert_eq!(s[1].raw.gyro, [101, -101, 17]);
    assert_eq!(s[2].raw.accel, [2, 4, 2050]);
    assert_eq!(s[0].raw.gyro_range, GyroRange::Dps2000);
    assert!(s.iter().all(|x| x.fsync.is_none()));
    imu.destroy().done();
}

#[test]
fn a_small_buffer_reads_whole_packets_only() {
    let fifo = packet3(H_ODR, [0; 3], [7; 3], 0, 500);
    let more = flat(vec![
        // 3 packets waiting, room for 1 (a 20-byte buffer).
        spi_read(Reg::INT_STATUS, &[0x00, 0x00, 48]),
        spi_read(Reg::FIFO_DATA, &fifo),
    ]);
    let mut imu = ready_spi(Config::default(), more);
    let mut buf = [0u8; 20];
    assert_eq!(collect(&mut imu, &mut buf).unwrap().len(), 1);
    let mut tiny = [0u8; 15];
    assert_eq!(imu.read_fifo(&mut tiny, |_| {}), Err(Error::InvalidConfig));
    imu.destroy().done();
}

#[test]
fn fifo_overflow_flushes_and_reports() {
    let mut fifo = Vec::new();
    fifo.extend(packet3(H_ODR, [0; 3], [1; 3], 0, 40_000));
    let more = flat(vec![
        spi_read(Reg::INT_STATUS, &[0x02, 0x08, 0x00]), // FIFO_FULL_INT, 2048 bytes
        spi_write(Reg::SIGNAL_PATH_RESET, 0x02),        // flush
        spi_read(Reg::INT_STATUS, &[0x00, 0x00, 16]),
        spi_read(Reg::FIFO_DATA, &fifo),
    ]);
    let mut imu = ready_spi(Config::default(), more);
    let mut buf = [0u8; 64];
    assert_eq!(collect(&mut imu, &mut buf), Err(Error::FifoOverflow));
    assert_eq!(imu.counters().fifo_overflows, 1);
    // The next read works.
    assert_eq!(collect(&mut imu, &mut buf).unwrap().len(), 1);
    imu.destroy().done();
}

#[test]
fn lost_framing_flushes_after_the_good_packets() {
    let mut fifo = packet3(H_ODR, [0; 3], [1; 3], 0, 100);
    fifo.extend([0x00; 16]); // header 0: no packet format
    let more = flat(vec![
        spi_read(Reg::INT_STATUS, &[0x00, 0x00, 32]),
        spi_read(Reg::FIFO_DATA, &fifo),
        spi_write(Reg::SIGNAL_PATH_RESET, 0x02),
    ]);
    let mut imu = ready_spi(Config::default(), more);
    let mut buf = [0u8; 32];
    assert_eq!(collect(&mut imu, &mut buf).unwrap().len(), 1);
    assert_eq!(imu.counters().malformed_reads, 1);
    imu.destroy().done();
}

#[test]
fn fsync_tags_the_first_sample_after_vsync() {
    let mut fifo = Vec::new();
    fifo.extend(packet3(H_ODR, [0; 3], [1; 3], 0, 2000));
    // FSYNC edge 20 counts (320 µs) before this ODR event; no timestamp of its own.
    fifo.extend(packet3(H_FSYNC, [0; 3], [2; 3], 0, 20));
    fifo.extend(packet3(H_ODR, [0; 3], [3; 3], 0, 2125));
    let more = flat(vec![
        spi_read(Reg::INT_STATUS, &[0x00, 0x00, 48]),
        spi_read(Reg::FIFO_DATA, &fifo),
    ]);
    let mut imu = ready_spi(Config::default(), more);
    let mut buf = [0u8; 64];
    let s = collect(&mut imu, &mut buf).unwrap();
    assert_eq!(s.len(), 3);
    assert_eq!(s[0].fsync, None);
    // One nominal period after the previous sample.
    assert_eq!(s[1].raw.t.nanos(), 32_000_000 + 1_000_000);
    assert_eq!(s[1].fsync.map(|d| d.nanos()), Some(320_000));
    assert_eq!(s[1].fsync_instant().unwrap().nanos(), 33_000_000 - 320_000);
    assert_eq!(s[2].raw.t.nanos(), 34_000_000);
    assert_eq!(s[2].fsync, None);
    imu.destroy().done();
}

#[test]
fn an_fsync_tag_on_the_first_packet_after_start_is_ignored() {
    let mut fifo = Vec::new();
    fifo.extend(packet3(H_ODR, [0; 3], [1; 3], 0, 3000));
    fifo.extend(packet3(H_FSYNC, [0; 3], [2; 3], 0, 7));
    // Re-start: the first packet after the flush is FSYNC-tagged.
    let mut after = packet3(H_FSYNC, [0; 3], [3; 3], 0, 9);
    after.extend(packet3(H_ODR, [0; 3], [4; 3], 0, 3300));
    let more = flat(vec![
        spi_read(Reg::INT_STATUS, &[0x00, 0x00, 32]),
        spi_read(Reg::FIFO_DATA, &fifo),
        spi_write(Reg::SIGNAL_PATH_RESET, 0x02),
        spi_read(Reg::INT_STATUS, &[0x00, 0x00, 32]),
        spi_read(Reg::FIFO_DATA, &after),
    ]);
    let mut imu = ready_spi(Config::default(), more);
    let mut buf = [0u8; 32];
    let s = collect(&mut imu, &mut buf).unwrap();
    // The very first timestamped packet was the ODR one, so this FSYNC counts.
    assert_eq!(s[1].fsync.map(|d| d.nanos()), Some(7 * 16_000));
    imu.flush_fifo().unwrap();
    let s = collect(&mut imu, &mut buf).unwrap();
    // No time base yet for the FSYNC packet: it is dropped, the tag with it.
    assert_eq!(s.len(), 1);
    assert_eq!(s[0].raw.gyro, [4; 3]);
    assert_eq!(s[0].fsync, None);
    imu.destroy().done();
}

#[test]
fn timestamp_wrap_is_seamless() {
    let config = Config {
        timestamp_resolution: TimestampResolution::Us1,
        ..Config::default()
    };
    let mut writes = default_config_writes();
    for w in writes.iter_mut() {
        if w.0 == Reg::TMST_CONFIG {
            w.1 = 0x21; // TMST_RES = 1 µs
        }
    }
    let mut fifo = Vec::new();
    for stamp in [64_536u16, 0, 1000, 2000] {
        fifo.extend(packet3(H_ODR, [0; 3], [5; 3], 0, stamp));
    }
    let mut t = spi_init(&writes);
    t.extend(flat(vec![
        spi_read(Reg::INT_STATUS, &[0x00, 0x00, 64]),
        spi_read(Reg::FIFO_DATA, &fifo),
    ]));
    let mut imu = Icm42688::new_spi(SpiMock::new(&t))
        .init(config, &mut NoopDelay::new())
        .map_err(|e| e.error)
        .unwrap();
    let mut buf = [0u8; 64];
    let s = collect(&mut imu, &mut buf).unwrap();
    let ns: Vec<i64> = s.iter().map(|x| x.raw.t.nanos()).collect();
    assert_eq!(
        ns,
        vec![64_536_000, 65_536_000, 66_536_000, 67_536_000],
        "1 ms steps across the 16-bit wrap"
    );
    assert_eq!(imu.decoder().timestamp().wraps(), 1);
    imu.destroy().done();
}

#[test]
fn invalid_markers_drop_the_sample_but_keep_time() {
    let mut fifo = Vec::new();
    // Gyro still starting: −32768 on every axis.
    fifo.extend(packet3(H_ODR, [1; 3], [i16::MIN; 3], 0, 100));
    fifo.extend(packet3(H_ODR, [1; 3], [9; 3], 0, 163));
    let more = flat(vec![
        spi_read(Reg::INT_STATUS, &[0x00, 0x00, 32]),
        spi_read(Reg::FIFO_DATA, &fifo),
    ]);
    let mut imu = ready_spi(Config::default(), more);
    let mut buf = [0u8; 32];
    let s = collect(&mut imu, &mut buf).unwrap();
    assert_eq!(s.len(), 1);
    assert_eq!(s[0].raw.t.nanos(), 163 * 16_000);
    assert_eq!(imu.decoder().invalid_samples(), 1);
    imu.destroy().done();
}

#[test]
fn gyro_group_delay_prior_for_the_lab() {
    // 585 Hz AAF (2nd order, ~385 µs) + 2nd-order UI filter at 250 Hz (~900 µs).
    let d = Config::default().gyro_group_delay().unwrap().nanos();
    assert!((1_280_000..1_290_000).contains(&d), "{d}");
    let fast = Config {
        odr: Odr::Hz8000,
        gyro_aaf: AafBandwidth::from_delt(63),
        gyro_ui_filter: UiFilter {
            order: FilterOrder::First,
            bandwidth: UiBandwidth::OdrDiv2,
        },
        ..Config::default()
    };
    let d = fast.gyro_group_delay().unwrap().nanos();
    assert!((90_000..100_000).contains(&d), "{d}"); // 57 + 40 µs
}

#[test]
fn fifo_packets_reach_the_stabilizer_through_the_queue_with_the_fsync_frame_start() {
    use gyrowarp_core::camera::{Camera, CameraConfig};
    use gyrowarp_core::pipeline::{ImuInput, ImuLink, Stabilizer, StabilizerConfig, WarpSource};
    use heapless::spsc::Queue;

    // Three packets 1 ms apart; the second carries an FSYNC edge 20 counts = 320 µs
    // before it (the camera's VSYNC wired to the FSYNC pin).
    let mut fifo = Vec::new();
    fifo.extend(packet3(H_ODR, [0, 0, 2048], [0, 0, 16], 0, 2000));
    fifo.extend(packet3(H_FSYNC, [0, 0, 2048], [0, 0, 16], 0, 20));
    fifo.extend(packet3(H_ODR, [0, 0, 2048], [0, 0, 16], 0, 2125));
    let more = flat(vec![
        spi_read(Reg::INT_STATUS, &[0x00, 0x00, 48]),
        spi_read(Reg::FIFO_DATA, &fifo),
    ]);
    let mut imu = ready_spi(Config::default(), more);
    let mut imu_q: Queue<ImuInput, 8> = Queue::new();
    let mut vsync_q: Queue<u32, 4> = Queue::new();
    let (mut imu_tx, mut imu_rx) = imu_q.split();
    let (mut vs_tx, mut vs_rx) = vsync_q.split();
    let mut link = ImuLink::new();
    let mut buf = [0u8; 64];
    // The read happens at µs-timer reading 50 000: the newest sample is stamped there,
    // the others by the FIFO clock's spacing (1 ms), the frame start 320 µs before the
    // tagged sample.
    let n = link.on_data_ready(&mut imu, 50_000, &mut buf, &mut imu_tx, Some(&mut vs_tx));
    assert_eq!(n, 3);
    imu.destroy().done();

    let mut cam = CameraConfig::pinhole(320, 240, 250.0, 250.0, 159.5, 119.5);
    cam.readout_time = 0.0;
    let cfg = StabilizerConfig {
        gyro_range: GyroRange::Dps2000,
        accel_range: AccelRange::G16,
        ..StabilizerConfig::default()
    };
    let mut s: Stabilizer<32, 2> = Stabilizer::new(cfg, Camera::new(&cam).unwrap()).unwrap();
    s.drain(&mut imu_rx, &mut vs_rx);
    // All three samples are in the timeline at the stamps above (µs → ns).
    let (first, newest) = s.timeline().span().unwrap();
    assert_eq!((first.nanos(), newest.nanos()), (48_000_000, 50_000_000));
    assert_eq!(*s.faults(), Default::default());
    // The frame started at 49 000 − 320 µs on the same timer; with a global shutter its
    // lookup span lies inside the timeline, so its table is built from these samples.
    let f = s.service(50_000).expect("the frame is covered");
    assert_eq!(f.t_frame.nanos(), 48_680_000);
    assert_eq!(f.frame, 0);
    assert_eq!(f.source, WarpSource::Fresh);
}

#[test]
fn a_wrong_who_am_i_at_start_up_is_counted_and_the_frames_get_the_identity() {
    use gyrowarp_core::camera::{Camera, CameraConfig};
    use gyrowarp_core::pipeline::{start_imu, ImuLink, Stabilizer, StabilizerConfig, WarpSource};

    // init: bank 0, soft reset, then WHO_AM_I reads 0x00 (a dead bus) instead of 0x47.
    let t = flat(vec![
        spi_write(Reg::REG_BANK_SEL, 0),
        spi_write(Reg::DEVICE_CONFIG, 0x01),
        spi_read(Reg::WHO_AM_I, &[0x00]),
    ]);
    let mut link = ImuLink::new();
    let r = start_imu(
        SpiMock::new(&t),
        Config::default(),
        &mut NoopDelay::new(),
        link.faults_mut(),
    );
    let Err(mut spi) = r else {
        panic!("a wrong WHO_AM_I must not give a driver")
    };
    spi.done();
    assert_eq!(link.faults().who_am_i, 1);
    assert_eq!(link.faults().init_bus_errors, 0);
    // No IMU: VSYNCs come, no sample does; the frame waits out the stall timeout (20 ms)
    // and is answered with the identity, not with a table from no data.
    let mut cam = CameraConfig::pinhole(320, 240, 250.0, 250.0, 159.5, 119.5);
    cam.readout_time = 0.01;
    let mut s: Stabilizer<32, 2> =
        Stabilizer::new(StabilizerConfig::default(), Camera::new(&cam).unwrap()).unwrap();
    s.frame_start(1_000);
    assert!(s.service(10_000).is_none());
    let f = s.service(30_000).expect("the stall answers the frame");
    assert_eq!(f.source, WarpSource::Identity);
    assert_eq!(s.faults().imu_stalls, 1);
}
