//! Gives the shared library a plain soname, so that programs linked against it by path record
//! `liboctobatch.so` and find it through their rpath or the loader's search path.

fn main() {
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux") {
        println!("cargo:rustc-cdylib-link-arg=-Wl,-soname,liboctobatch.so");
    }
    println!("cargo:rerun-if-changed=build.rs");
}
