//! `recon_cloud`: what `palpate recon` does after reading a log, on a cloud of fuzzed
//! contacts. The first byte holds options: bit 0 the depth (4 or 5; deeper grids take
//! longer than a fuzz iteration should), bit 1 `--watertight`, bit 2 an object pose in the
//! header (else the cloud is in the world frame), bit 3 a second pose in every other step
//! (a moving object), bit 4 no voxel down-sampling, bit 5 the built-in truth's lookup.
//! The rest is contacts of `CONTACT_BYTES`, a step each. The cloud goes through
//! `LogCloudBuilder`, `reconstruct` and `evaluate` against a truth placed as a built-in
//! one: typed errors, or a valid mesh whose vertices are finite and a coverage in [0, 1].
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| palpate_fuzz::inputs::recon_cloud(data));
