//! Plans and structures: any bytes read to a plan or an error; a plan's
//! bricks placed together as a structure or an error naming the overlap.
#![no_main]
use brickplan_shared::brick::Library;
use brickplan_shared::format::{parse, plan};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(v) = parse(text) else { return };
    let library = Library::standard();
    if let Ok(p) = plan::read_plan(&v, &library) {
        let _ = plan::structure_assembly(&p, &library);
    }
});
