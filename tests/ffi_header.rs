//! ffi/include/halfcar.h is what cbindgen makes of ffi/src today.
//! Regenerate after changing the C ABI:
//! `HALFCAR_BLESS=1 cargo test --release --test ffi_header`.

use std::path::PathBuf;

#[test]
fn checked_in_header_is_cbindgen_output() {
    let ffi = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("ffi");
    let config = cbindgen::Config::from_file(ffi.join("cbindgen.toml")).expect("cbindgen.toml");
    let bindings = cbindgen::Builder::new()
        .with_crate(&ffi)
        .with_config(config)
        .generate()
        .expect("cbindgen parses ffi/src");
    let mut generated = Vec::new();
    bindings.write(&mut generated);
    let generated = String::from_utf8(generated).expect("header is UTF-8");
    let path = ffi.join("include/halfcar.h");
    if std::env::var_os("HALFCAR_BLESS").is_some() {
        std::fs::write(&path, &generated).expect("write header");
    }
    let checked_in = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        checked_in == generated,
        "ffi/include/halfcar.h is stale: run HALFCAR_BLESS=1 cargo test --release --test ffi_header"
    );
    for symbol in [
        "halfcar_create",
        "halfcar_step",
        "HALFCAR_OK",
        "HalfcarState",
    ] {
        assert!(generated.contains(symbol), "header lacks {symbol}");
    }
}
