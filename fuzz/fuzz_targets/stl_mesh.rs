//! `stl_mesh`: an STL file, binary or ASCII, as a mesh (see `mesh_file`).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| palpate_fuzz::inputs::stl_mesh(data));
