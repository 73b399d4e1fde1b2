//! Holder of the cross-crate integration tests in `tests/`; it has no product code.
//!
//! The tests build as one binary (`tests/tests.rs`), drive the real `platformd` binary and the
//! library crates over the pseudo-terminal loopback, and share the harness in `tests/util.rs`.
