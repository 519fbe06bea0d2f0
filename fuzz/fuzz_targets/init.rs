//! The C ABI with arbitrary parameters and settings (every bit pattern): init returns OK or
//! ERR_CONFIG, never anything else; a blank storage that failed init (which writes nothing)
//! is refused by step; a
//! successful init then steps arbitrary frames to finite outputs.
#![no_main]

mod common;

use core::mem::{size_of, MaybeUninit};

use imuguard::*;
use imuguard_core::Output;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let np = size_of::<ImuguardParams>();
    let nc = size_of::<ImuguardConfig>();
    if data.len() < np + nc + 1 {
        return;
    }
    let mut p = MaybeUninit::<ImuguardParams>::uninit();
    let mut c = MaybeUninit::<ImuguardConfig>::uninit();
    // SAFETY: valid out-pointers; then every byte of each repr(C) struct is overwritten. Only
    // the plain-data fields are read (f32, u8, u16, u32: every bit pattern is a value), and
    // the padding bytes are never interpreted.
    let (p, c) = unsafe {
        imuguard_params_paper(p.as_mut_ptr());
        imuguard_config_default(c.as_mut_ptr());
        let (mut p, mut c) = (p.assume_init(), c.assume_init());
        // Start from the valid defaults and overwrite a prefix chosen by the first byte, so
        // the fuzzer reaches both the rejections and the valid configurations.
        let keep = data[0] as usize;
        let pb = core::slice::from_raw_parts_mut(&mut p as *mut ImuguardParams as *mut u8, np);
        let cb = core::slice::from_raw_parts_mut(&mut c as *mut ImuguardConfig as *mut u8, nc);
        for (i, b) in pb.iter_mut().enumerate() {
            if i * 4 < keep {
                *b = data[1 + i];
            }
        }
        for (i, b) in cb.iter_mut().enumerate() {
            if i * 2 < keep {
                *b = data[1 + np + i];
            }
        }
        (p, c)
    };
    let mut storage = MaybeUninit::<ImuguardStorage>::zeroed();
    // SAFETY: valid pointers.
    let st = unsafe { imuguard_init(storage.as_mut_ptr(), &p, &c) };
    assert!(
        st == IMUGUARD_OK || st == IMUGUARD_ERR_CONFIG,
        "init returned {st}"
    );
    let mut out = Output::default();
    for chunk in data[1 + np + nc..]
        .chunks_exact(common::FRAME_BYTES)
        .take(256)
    {
        let f = common::frame(chunk);
        // SAFETY: storage either initialised or left blank (zeros) by the failed init.
        let s = unsafe { imuguard_step(storage.as_mut_ptr(), &f, &mut out) };
        if st == IMUGUARD_OK {
            common::check(&out, s);
        } else {
            assert_eq!(s, IMUGUARD_ERR_NOT_INITIALISED);
        }
    }
});
