//! Shape documents (brickplan's form and StableLego task graphs): any bytes
//! read to a shape or an error, never a panic; a shape read writes back to
//! the same shape.
#![no_main]
use brickplan_shared::brick::Library;
use brickplan_shared::format::{parse, shape};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(v) = parse(text) else { return };
    let library = Library::standard();
    if let Ok(s) = shape::read_shape(&v, &library) {
        let again = serde_json::to_value(shape::write_shape(&s)).unwrap();
        assert_eq!(shape::read_shape(&again, &library).unwrap(), s);
    }
});
