//! `gvln`: houses, physics, rendering and VLN evaluation from the command line.
fn main() {
    println!("gvln {}", env!("CARGO_PKG_VERSION"));
}
