//! Policy files: read to a network or an error, allocating no more than the
//! file carries.
#![no_main]
use brickplan_shared::format::{parse, policy};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(v) = parse(text) else { return };
    let _ = policy::read_policy(&v);
});
