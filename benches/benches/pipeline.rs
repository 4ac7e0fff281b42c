//! Pipeline benchmark (in progress).
fn main() {}
