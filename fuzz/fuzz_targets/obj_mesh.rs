//! `obj_mesh`: an OBJ file as a mesh (see `mesh_file`).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| palpate_fuzz::inputs::obj_mesh(data));
