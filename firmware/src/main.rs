//! Test firmware for QEMU `mps2-an386` (Cortex-M4 with FPU).
//!
//! 1. Runs the C example (examples/c/imuguard_example.c, compiled with arm-none-eabi-gcc
//!    against include/imuguard.h): the header and the library work from C firmware.
//! 2. Replays the recorded sensor sequence (cargo xtask vectors) through `imuguard_step`,
//!    compares every output with the host build's (max abs error over the attitude and rate
//!    feedback; the isolated sensor, feedback source and state must match exactly), and counts
//!    instructions per tick with SysTick (QEMU `-icount shift=0`: one SysTick count per 40
//!    instructions on this machine model).
//! 3. Prints one line `IMUGUARD_FW {json}` over semihosting and exits (status 0 when parity
//!    holds and the C example passed).
#![no_std]
#![no_main]

use core::mem::size_of;

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use imuguard::*;

static VECTORS: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/vectors.bin"));
static mut STORAGE: ImuguardStorage = ImuguardStorage {
    opaque: [0; IMUGUARD_STORAGE_WORDS],
};

extern "C" {
    fn imuguard_c_example() -> i32;
    fn imuguard_module_example(checksum: *mut u32) -> i32;
}

/// Bytes below the stack pointer painted before a measured call (far more than any call uses).
const PAINT_BYTES: usize = 16 * 1024;
const PAINT: u32 = 0xC0FF_EE11;

/// Fill the `PAINT_BYTES` below the stack pointer with `PAINT` (inline: no frame of its own
/// below the caller's).
#[inline(always)]
fn paint_stack() {
    let sp = cortex_m::register::msp::read() as usize;
    let mut a = (sp - PAINT_BYTES) & !3;
    while a < (sp & !3) {
        // SAFETY: below the stack pointer, unused until the next call (no interrupts run).
        unsafe { core::ptr::write_volatile(a as *mut u32, PAINT) };
        a += 4;
    }
}

/// The deepest stack use since `paint_stack`, bytes below the stack pointer.
#[inline(always)]
fn stack_used() -> u32 {
    let sp = cortex_m::register::msp::read() as usize & !3;
    let mut a = (sp - PAINT_BYTES) & !3;
    // SAFETY: as above.
    while a < sp && unsafe { core::ptr::read_volatile(a as *const u32) } == PAINT {
        a += 4;
    }
    (sp - a) as u32
}

/// SysTick counts per executed instruction under `-icount shift=0` on mps2-an386.
const INSTRUCTIONS_PER_COUNT: u32 = 40;

fn word(at: usize) -> u32 {
    let mut b = [0u8; 4];
    b.copy_from_slice(VECTORS.get(at..at + 4).unwrap_or(&[0; 8]));
    u32::from_le_bytes(b)
}

#[inline(never)]
fn empty(_: &ImuguardFrame, _: &mut ImuguardOutput) -> i32 {
    core::hint::black_box(0)
}

#[entry]
fn main() -> ! {
    paint_stack();
    let c_example = unsafe { imuguard_c_example() };
    let stack_c_example = stack_used();
    // The reference integration (examples/c/px4_module): its checksum is compared with the
    // host build's by scripts/embedded-report.
    let mut module_checksum = 0u32;
    paint_stack();
    let module = unsafe { imuguard_module_example(&mut module_checksum) };
    let stack_module = stack_used();

    let mut cp = cortex_m::Peripherals::take().unwrap();
    cp.SYST.set_clock_source(SystClkSource::Core);
    cp.SYST.set_reload(0x00FF_FFFF);
    cp.SYST.clear_current();
    cp.SYST.enable_counter();
    let now = || cortex_m::peripheral::SYST::get_current();
    let elapsed = |a: u32, b: u32| a.wrapping_sub(b) & 0x00FF_FFFF; // down-counter

    // Check the 40-instructions-per-count scale: a loop of exactly 2 x 100,000 instructions.
    let t0 = now();
    unsafe {
        core::arch::asm!("2:", "subs {0}, #1", "bne 2b", inout(reg) 100_000u32 => _,
                         options(nomem, nostack));
    }
    let t1 = now();
    let calib_counts = elapsed(t0, t1).max(1);
    let instructions_per_count_x100 = 200_000 * 100 / calib_counts;

    let ok_header = word(0) == u32::from_le_bytes(*b"IMGV") && word(4) == 2;
    let ticks = word(8) as usize;
    let frame_bytes = word(12) as usize;
    let out_words = word(16) as usize;
    let (pb, cb) = (word(20) as usize, word(24) as usize);
    let rec = frame_bytes + 4 * out_words;
    let first = 28 + pb + cb;
    let ok_layout = ok_header
        && frame_bytes == size_of::<ImuguardFrame>()
        && pb == size_of::<ImuguardParams>()
        && cb == size_of::<ImuguardConfig>()
        && out_words == 9
        && VECTORS.len() == first + ticks * rec;

    // The vehicle and settings the host sequence was flown with (the paper quad, or the hexa).
    let storage = unsafe { &mut *core::ptr::addr_of_mut!(STORAGE) };
    let mut stack_init = 0;
    let init = if ok_layout {
        // SAFETY: the header holds a raw ImuguardParams and ImuguardConfig (checked sizes):
        // plain data of f32, u8, u16 and u32 fields, read unaligned.
        unsafe {
            let p: ImuguardParams = core::ptr::read_unaligned(VECTORS.as_ptr().add(28) as *const _);
            let c: ImuguardConfig =
                core::ptr::read_unaligned(VECTORS.as_ptr().add(28 + pb) as *const _);
            paint_stack();
            let st = imuguard_init(storage, &p, &c);
            stack_init = stack_used();
            st
        }
    } else {
        IMUGUARD_ERR_CONFIG
    };

    let mut out = unsafe { core::mem::zeroed::<ImuguardOutput>() };
    let (mut sum, mut max, mut overhead) = (0u64, 0u32, u32::MAX);
    let mut max_at = (0u32, 0u8, 0u8); // tick, its fresh bits, its feedback source
                                       // The deepest stack of any tick (the loop's other calls, the SysTick reads and `empty`,
                                       // use less).
    paint_stack();
    // Split by mode: monitoring (the IMU's feedback) and recovering.
    let (mut sum_mon, mut n_mon, mut max_mon) = (0u64, 0u32, 0u32);
    let (mut max_err, mut mismatches, mut faults) = (0.0f32, 0u32, 0u32);
    for k in 0..if ok_layout { ticks } else { 0 } {
        let at = first + k * rec;
        // SAFETY: the record holds a raw ImuguardFrame (checked size), read unaligned.
        let frame: ImuguardFrame =
            unsafe { core::ptr::read_unaligned(VECTORS.as_ptr().add(at) as *const ImuguardFrame) };
        // The cost of the measurement itself (the same call shape, doing nothing).
        let t0 = now();
        empty(&frame, &mut out);
        let t1 = now();
        overhead = overhead.min(elapsed(t0, t1));
        let t0 = now();
        let st = unsafe { imuguard_step(storage, &frame, &mut out) };
        let t1 = now();
        let d = elapsed(t0, t1);
        sum += d as u64;
        if d > max {
            max = d;
            max_at = (k as u32, frame.fresh, out.source as u8);
        }
        if out.source == FeedbackSource::Imu {
            sum_mon += d as u64;
            n_mon += 1;
            max_mon = max_mon.max(d);
        }
        if st != IMUGUARD_OK {
            faults += 1;
        }
        let w = |i: usize| f32::from_bits(word(at + frame_bytes + 4 * i));
        let fb = &out.feedback;
        let got = [
            fb.attitude[0],
            fb.attitude[1],
            fb.attitude[2],
            fb.rates[0],
            fb.rates[1],
            fb.rates[2],
        ];
        for (i, g) in got.iter().enumerate() {
            let e = (g - w(i)).abs();
            if !(e <= max_err) {
                max_err = if e.is_nan() { f32::INFINITY } else { e };
            }
        }
        if out.isolated as u8 as f32 != w(6)
            || out.source as u8 as f32 != w(7)
            || out.state as u8 as f32 != w(8)
        {
            mismatches += 1;
        }
    }
    let stack_step = stack_used();
    paint_stack();
    let reset = unsafe { imuguard_reset(storage) };
    let stack_reset = stack_used();
    let n = ticks.max(1) as u64;
    let oh = if overhead == u32::MAX { 0 } else { overhead };
    let mean = (sum * INSTRUCTIONS_PER_COUNT as u64) / n;
    let mean = mean.saturating_sub((oh * INSTRUCTIONS_PER_COUNT) as u64);
    let worst = (max.saturating_sub(oh)) * INSTRUCTIONS_PER_COUNT;
    let mon_mean = (sum_mon * INSTRUCTIONS_PER_COUNT as u64) / (n_mon.max(1) as u64);
    let mon_mean = mon_mean.saturating_sub((oh * INSTRUCTIONS_PER_COUNT) as u64);
    let n_rec = (ticks as u64).saturating_sub(n_mon as u64).max(1);
    let rec_mean = ((sum - sum_mon) * INSTRUCTIONS_PER_COUNT as u64) / n_rec;
    let rec_mean = rec_mean.saturating_sub((oh * INSTRUCTIONS_PER_COUNT) as u64);
    let mon_max = max_mon.saturating_sub(oh) * INSTRUCTIONS_PER_COUNT;
    // The error as an integer count of 1e-9 (no float formatting on the target).
    let err_nano = if max_err.is_finite() {
        (max_err * 1.0e9) as u32
    } else {
        u32::MAX
    };
    hprintln!(
        "IMUGUARD_FW {{\"ticks\": {}, \"layout_ok\": {}, \"init\": {}, \"state_bytes\": {}, \"instructions_per_tick_mean\": {}, \"instructions_per_tick_max\": {}, \"overhead_instructions\": {}, \"parity_max_abs_err_nano\": {}, \"discrete_mismatches\": {}, \"status_not_ok\": {}, \"c_example\": {}, \"instructions_per_count_x100\": {}, \"monitoring_ticks\": {}, \"monitoring_mean\": {}, \"monitoring_max\": {}, \"recovering_mean\": {}, \"max_tick\": {}, \"max_tick_fresh\": {}, \"max_tick_source\": {}, \"stack_bytes_init\": {}, \"stack_bytes_step\": {}, \"stack_bytes_c_example\": {}, \"stack_bytes_reset\": {}, \"reset\": {}, \"module\": {}, \"module_checksum\": {}, \"stack_bytes_module\": {}}}",
        ticks,
        ok_layout,
        init,
        imuguard_state_bytes(),
        mean,
        worst,
        oh * INSTRUCTIONS_PER_COUNT,
        err_nano,
        mismatches,
        faults,
        c_example,
        instructions_per_count_x100,
        n_mon,
        mon_mean,
        mon_max,
        rec_mean,
        max_at.0,
        max_at.1,
        max_at.2,
        stack_init,
        stack_step,
        stack_c_example,
        stack_reset,
        reset,
        module,
        module_checksum,
        stack_module
    );
    let pass = ok_layout
        && init == 0
        && c_example == 0
        && module == 0
        && mismatches == 0
        && max_err <= 1.0e-4;
    debug::exit(if pass {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    loop {}
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    hprintln!("IMUGUARD_FW panic");
    debug::exit(debug::EXIT_FAILURE);
    loop {}
}
