//! Benchmarks of the kernel loops (filled in below).
fn main() {}
