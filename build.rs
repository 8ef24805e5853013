//! Gives the shared library a plain soname, so that programs linked against it by path record
//! `liboctobatch.so` and find it through their rpath or the loader's search path; and sets the
//! cfg `octobatch_unoptimized` in builds without optimisation (opt-level 0), where some tests use
//! less data (debug assertions alone do not say that: the `ci` profile optimises with them on).

fn main() {
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux") {
        println!("cargo:rustc-cdylib-link-arg=-Wl,-soname,liboctobatch.so");
    }
    println!("cargo:rustc-check-cfg=cfg(octobatch_unoptimized)");
    if std::env::var("OPT_LEVEL").as_deref() == Ok("0") {
        println!("cargo:rustc-cfg=octobatch_unoptimized");
    }
    println!("cargo:rerun-if-changed=build.rs");
}
