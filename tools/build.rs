//! Sets the cfg `octobatch_unoptimized` in builds without optimisation (opt-level 0), where the
//! tool's tests use less data, as the library's build script does for its own.

fn main() {
    println!("cargo:rustc-check-cfg=cfg(octobatch_unoptimized)");
    if std::env::var("OPT_LEVEL").as_deref() == Ok("0") {
        println!("cargo:rustc-cfg=octobatch_unoptimized");
    }
    println!("cargo:rerun-if-changed=build.rs");
}
