//! `ply_mesh`: a PLY file as a mesh (see `mesh_file`) and as a point cloud (`palpate recon
//! --points` writes clouds as PLY), whose validation must not panic.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| palpate_fuzz::inputs::ply_mesh(data));
