//! The C ABI (`morphwatt::ffi`) called from Rust, and the committed header.

mod header;
