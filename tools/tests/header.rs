//! The library's committed C header equals what the pinned cbindgen generates from its sources
//! now.
//!
//! Run with `OCTOBATCH_BLESS=1` to rewrite the header instead of comparing. (A test of the
//! library that lives in this package, so that the library's own test builds, instrumented ones
//! included, do not compile cbindgen and its dependencies.)

use std::ffi::CStr;
use std::path::Path;

#[test]
fn header_is_current() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let config = cbindgen::Config::from_file(root.join("cbindgen.toml")).expect("cbindgen.toml");
    // SAFETY: ob_version_string returns a pointer to a static NUL-terminated string.
    let version = unsafe { CStr::from_ptr(octobatch::ffi::ob_version_string()) };
    assert!(
        config
            .after_includes
            .as_deref()
            .unwrap_or("")
            .contains(&format!(
                "#define OCTOBATCH_VERSION_STRING \"{}\"",
                version.to_str().unwrap()
            )),
        "the version macros in cbindgen.toml must match the library's version (Cargo.toml)"
    );
    let bindings = cbindgen::Builder::new()
        .with_config(config)
        .with_src(root.join("src/lib.rs"))
        .generate()
        .expect("cbindgen generates the header");
    let mut generated = Vec::new();
    bindings.write(&mut generated);
    let generated = String::from_utf8(generated).unwrap();
    let path = root.join("include/octobatch/octobatch.h");
    if std::env::var_os("OCTOBATCH_BLESS").is_some() {
        std::fs::write(&path, &generated).unwrap();
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == generated,
        "include/octobatch/octobatch.h is stale: run `OCTOBATCH_BLESS=1 cargo test -p octobatch-tools --test header`"
    );
}
