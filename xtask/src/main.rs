//! Project tasks.
//!
//! - `cargo run -p xtask -- header [--check]`: generate `include/imuguard.h` from
//!   `crates/imuguard_capi` with cbindgen (`--check`: fail when the committed header differs).
//! - `cargo run -p xtask -- vectors [PATH]`: the recorded sensor sequence and the host outputs
//!   for the emulated Cortex-M4F run (default `target/embedded/vectors.bin`; see vectors.rs).

use std::path::PathBuf;
use std::process::ExitCode;

mod vectors;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn header() -> Result<String, String> {
    let crate_dir = root().join("crates/imuguard_capi");
    let config = cbindgen::Config::from_file(crate_dir.join("cbindgen.toml"))
        .map_err(|e| format!("cbindgen.toml: {e}"))?;
    let bindings = cbindgen::Builder::new()
        .with_crate(&crate_dir)
        .with_config(config)
        .generate()
        .map_err(|e| format!("cbindgen: {e}"))?;
    let mut out = Vec::new();
    bindings.write(&mut out);
    let text = String::from_utf8(out).map_err(|e| e.to_string())?;
    c_names(&text)
}

/// The Rust doc links of the shared docs (the core's `Frame` and `Output`) as the C names
/// they stand for; an error when a Rust-only link or path is left in the header.
fn c_names(text: &str) -> Result<String, String> {
    const NAMES: [(&str, &str); 17] = [
        ("[`FAULT_MOTORS`]", "`IMUGUARD_FAULT_MOTORS`"),
        ("[`Health::usable`]", "`ImuguardRecoveryHealth::usable`"),
        (
            "[`MAX_CORRECTION_AGE_US`]",
            "`IMUGUARD_MAX_CORRECTION_AGE_US`",
        ),
        ("(`why::*`; 0: usable,", "(`IMUGUARD_HEALTH_*`; 0: usable,"),
        ("[`Guard::reset`](super::Guard::reset)", "`imuguard_reset`"),
        (
            "[`DetectorConfig::heading_drift_nominal`](super::DetectorConfig)",
            "`ImuguardConfig::heading_drift_nominal`",
        ),
        (
            "[`DetectorConfig::ins_threshold`](super::DetectorConfig)",
            "`ImuguardConfig::ins_threshold`",
        ),
        ("[`ImuguardStorage`]", "`ImuguardStorage`"),
        (
            "[`Output::isolated_motor`]",
            "`ImuguardOutput::isolated_motor`",
        ),
        ("[`STALE_US`]", "`IMUGUARD_STALE_US_*`"),
        ("[`Sensor::Actuator`]", "`IMUGUARD_SENSOR_ACTUATOR`"),
        ("[`flags`]", "`IMUGUARD_REPORT_*`"),
        ("[`fresh`]", "`IMUGUARD_FRESH_*`"),
        ("(bit `GROUP_*`)", "(bit `IMUGUARD_GROUP_*`)"),
        (
            "(the fresh bit\n  // `VELOCITY`, 32;",
            "(the fresh bit\n  // `IMUGUARD_FRESH_VELOCITY`;",
        ),
        (" (`drift.rs`)", ""),
        ("`u32` microseconds", "`uint32_t` microseconds"),
    ];
    let mut text = text.to_string();
    for (rust, c) in NAMES {
        text = text.replace(rust, c);
    }
    for bad in ["[`", "](", "super::", "crate::", "Self::"] {
        if let Some(at) = text.find(bad) {
            let line = text[..at].lines().count();
            return Err(format!(
                "include/imuguard.h line {line}: a Rust-only name ({bad}...); add it to c_names"
            ));
        }
    }
    Ok(text)
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("header") => {
            let path = root().join("include/imuguard.h");
            let text = match header() {
                Ok(t) => t,
                Err(e) => {
                    eprintln!("xtask header: {e}");
                    return ExitCode::FAILURE;
                }
            };
            if args.iter().any(|a| a == "--check") {
                let old = std::fs::read_to_string(&path).unwrap_or_default();
                if old != text {
                    eprintln!(
                        "xtask header: include/imuguard.h is stale; run `cargo run -p xtask -- header`"
                    );
                    return ExitCode::FAILURE;
                }
                println!("include/imuguard.h is up to date");
            } else {
                std::fs::create_dir_all(path.parent().unwrap()).ok();
                if let Err(e) = std::fs::write(&path, text) {
                    eprintln!("xtask header: {e}");
                    return ExitCode::FAILURE;
                }
                println!("wrote include/imuguard.h");
            }
            ExitCode::SUCCESS
        }
        Some("vectors") => {
            let mut rest: Vec<&String> = args.iter().skip(1).collect();
            let mut vehicle = "paper".to_string();
            if let Some(i) = rest.iter().position(|a| *a == "--vehicle") {
                match rest.get(i + 1) {
                    Some(v) => vehicle = v.to_string(),
                    None => {
                        eprintln!("xtask vectors: --vehicle needs a name (paper, hexa)");
                        return ExitCode::from(2);
                    }
                }
                rest.drain(i..i + 2);
            }
            let path = rest
                .first()
                .map(PathBuf::from)
                .unwrap_or_else(|| root().join("target/embedded/vectors.bin"));
            match vectors::generate(&vehicle) {
                Ok((bytes, summary)) => {
                    std::fs::create_dir_all(path.parent().unwrap()).ok();
                    if let Err(e) = std::fs::write(&path, bytes) {
                        eprintln!("xtask vectors: {e}");
                        return ExitCode::FAILURE;
                    }
                    println!("wrote {}: {summary}", path.display());
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("xtask vectors: {e}");
                    ExitCode::FAILURE
                }
            }
        }
        _ => {
            eprintln!("usage: cargo run -p xtask -- header [--check] | vectors [PATH] [--vehicle paper|hexa]");
            ExitCode::from(2)
        }
    }
}
