//! `ins-cli` entry point.
fn main() {}
