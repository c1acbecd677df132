//! Marks this build as the fuzz crate's: `src/bag/mod.rs` leaves out what needs the rest
//! of palpate.
fn main() {
    println!("cargo:rustc-check-cfg=cfg(palpate_fuzz)");
    println!("cargo:rustc-cfg=palpate_fuzz");
}
