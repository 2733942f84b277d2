//! Brick libraries (both forms) and inventories read against them.
#![no_main]
use brickplan_shared::brick::Library;
use brickplan_shared::format::{library, parse};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(v) = parse(text) else { return };
    if let Ok(doc) = library::read_library(&v) {
        let _ = library::read_inventory(&v, &doc.library);
    }
    let _ = library::read_inventory(&v, &Library::standard());
});
