//! LDraw files read back into placements: placements or an error.
#![no_main]
use brickplan_shared::brick::Library;
use brickplan_shared::format::export;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = export::read_ldraw(text, &Library::standard());
});
