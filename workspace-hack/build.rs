//! Cargo builds a crate's `[build-dependencies]` only for its build script: this one makes the
//! host-side feature requests of `Cargo.toml` count, and does nothing else.

fn main() {}
