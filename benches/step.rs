//! Benchmark of one full step (filled in below).
fn main() {}
