//! Empty: the check is `tests/format.rs`.
