//! MagicaVoxel `.vox` files: a shape or an error.
#![no_main]
use brickplan_shared::format::vox;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = vox::read_vox(data, "fuzz");
});
