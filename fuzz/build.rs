//! Marks this build as the fuzz crate's: `src/bag/mod.rs` leaves out what needs the rest
//! of palpate. With the `palpate` feature, also embeds the rpath to MuJoCo's library that
//! palpate's own build script gives palpate's binaries (a dependency's link arguments do
//! not reach this crate's targets).
fn main() {
    println!("cargo:rustc-check-cfg=cfg(palpate_fuzz)");
    println!("cargo:rustc-cfg=palpate_fuzz");
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    if std::env::var_os("CARGO_FEATURE_PALPATE").is_some() {
        if let Ok(dir) = std::env::var("MUJOCO_DYNAMIC_LINK_DIR") {
            println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
        }
    }
}
