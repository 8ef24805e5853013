//! Gives the shared library its versioned soname `liboctobatch.so.<abi>` (the ABI version of
//! `[package.metadata.octobatch]` in Cargo.toml), as Debian's libraries have; and sets the cfg
//! `octobatch_unoptimized` in builds without optimisation (opt-level 0), where some tests use less
//! data (debug assertions alone do not say that: the `ci` profile optimises with them on); and
//! sets the cfg `octobatch_avx512` on x86-64 where the compiler takes AVX-512 target features
//! (stable from Rust 1.89; the crate builds from 1.82), for the packet walk's AVX-512 build.

/// The ABI version: the `abi = "<n>"` line of Cargo.toml.
fn abi_version() -> String {
    let manifest = std::fs::read_to_string("Cargo.toml").expect("Cargo.toml is readable");
    manifest
        .lines()
        .find_map(|line| line.strip_prefix("abi = \""))
        .and_then(|rest| rest.strip_suffix('"'))
        .filter(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
        .expect("Cargo.toml has a line abi = \"<number>\"")
        .to_string()
}

fn main() {
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux") {
        let abi = abi_version();
        println!("cargo:rustc-cdylib-link-arg=-Wl,-soname,liboctobatch.so.{abi}");
    }
    println!("cargo:rerun-if-changed=Cargo.toml");
    println!("cargo:rustc-check-cfg=cfg(octobatch_unoptimized)");
    if std::env::var("OPT_LEVEL").as_deref() == Ok("0") {
        println!("cargo:rustc-cfg=octobatch_unoptimized");
    }
    println!("cargo:rustc-check-cfg=cfg(octobatch_avx512)");
    if std::env::var("CARGO_CFG_TARGET_ARCH").as_deref() == Ok("x86_64") {
        // (Allowing warnings, as under `cargo clippy -- -D warnings` the probe is linted too.)
        let avx512 = "#![allow(warnings)] #[target_feature(enable = \"avx512f,avx512vl\")] \
                      pub unsafe fn probe() {}";
        if autocfg::new().probe_raw(avx512).is_ok() {
            println!("cargo:rustc-cfg=octobatch_avx512");
        }
    }
    println!("cargo:rerun-if-changed=build.rs");
}
