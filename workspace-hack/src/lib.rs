//! No code: this crate only asks for dependency features (see its `Cargo.toml`), so that
//! `cargo run --release -- run` and then `cargo test --release --workspace` build every shared
//! dependency once.
