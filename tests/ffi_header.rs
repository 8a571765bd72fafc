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
        "halfcar_coordinate_name",
        "halfcar_channel_unit",
        "halfcar_get_events",
        "HALFCAR_INVALID_HANDLE",
        "HALFCAR_OUT_OF_BOUNDS",
    ] {
        assert!(generated.contains(symbol), "header lacks {symbol}");
    }
    // The rules a C caller needs and cbindgen would drop with the crate doc:
    // the coordinate order, the threading rule, the handle rule, the limits.
    let preamble = &generated[..generated.find("#ifndef HALFCAR_H").expect("guard")];
    for (i, name) in halfcar_core::coords::COORD_NAMES.iter().enumerate() {
        assert!(
            preamble.contains(&format!("{i} {name} [")),
            "the preamble lacks coordinate {i} {name}"
        );
    }
    for rule in [
        "Threads:",
        "not thread-safe",
        "undefined behaviour",
        "Limits:",
    ] {
        assert!(preamble.contains(rule), "the preamble lacks {rule:?}");
    }
}
