//! Put memory.x where cortex-m-rt's link.x finds it and link with link.x.
//! (Link arguments come from here, not from rustflags, so that setting
//! RUSTFLAGS="-C target-cpu=cortex-m7" does not drop them.)
use std::{env, fs, path::PathBuf};

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("OUT_DIR"));
    fs::copy("memory.x", out.join("memory.x")).expect("copy memory.x");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rustc-link-arg=-Tlink.x");
    println!("cargo:rerun-if-changed=memory.x");
    println!("cargo:rerun-if-changed=build.rs");
}
