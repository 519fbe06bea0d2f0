//! memory.x for cortex-m-rt, the recorded vectors, and the C example compiled with
//! arm-none-eabi-gcc against include/imuguard.h.
use std::path::PathBuf;

fn main() {
    let out = PathBuf::from(std::env::var("OUT_DIR").unwrap());
    let here = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap());
    std::fs::copy(here.join("memory.x"), out.join("memory.x")).unwrap();
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");

    let vectors = std::env::var("IMUGUARD_VECTORS")
        .map(PathBuf::from)
        .unwrap_or_else(|_| here.join("../target/embedded/vectors.bin"));
    std::fs::copy(&vectors, out.join("vectors.bin")).unwrap_or_else(|e| {
        panic!(
            "{}: {e} (generate it: cargo run --release -p xtask -- vectors)",
            vectors.display()
        )
    });
    println!("cargo:rerun-if-changed={}", vectors.display());
    println!("cargo:rerun-if-env-changed=IMUGUARD_VECTORS");

    let example = here.join("../examples/c/imuguard_example.c");
    cc::Build::new()
        .compiler("arm-none-eabi-gcc")
        .archiver("arm-none-eabi-ar")
        .file(&example)
        .include(here.join("../include"))
        .flag("-std=c99")
        .flag("-mcpu=cortex-m4")
        .flag("-mthumb")
        .flag("-mfloat-abi=hard")
        .flag("-mfpu=fpv4-sp-d16")
        .flag("-Wall")
        .flag("-Wextra")
        .flag("-Werror")
        .opt_level(2)
        .compile("imuguard_example");
    println!("cargo:rerun-if-changed={}", example.display());

    // The reference integration (a 400 Hz PX4-style module), its floats without contraction
    // so that the host build computes the same bits (CI compares their checksums).
    let module = here.join("../examples/c/px4_module/imuguard_module.c");
    cc::Build::new()
        .compiler("arm-none-eabi-gcc")
        .archiver("arm-none-eabi-ar")
        .file(&module)
        .include(here.join("../include"))
        .include(here.join("../examples/c/px4_module"))
        .flag("-std=c99")
        .flag("-mcpu=cortex-m4")
        .flag("-mthumb")
        .flag("-mfloat-abi=hard")
        .flag("-mfpu=fpv4-sp-d16")
        .flag("-ffp-contract=off")
        .flag("-Wall")
        .flag("-Wextra")
        .flag("-Wpedantic")
        .flag("-Wconversion")
        .flag("-Werror")
        .opt_level(2)
        .compile("imuguard_module");
    println!("cargo:rerun-if-changed={}", module.display());
    println!("cargo:rerun-if-changed=../examples/c/px4_module/imuguard_paper_400hz.h");
    println!("cargo:rerun-if-changed=../include/imuguard.h");
}
