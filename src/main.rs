//! The `zfd` command line (placeholder until the simulator lands).
fn main() {}
