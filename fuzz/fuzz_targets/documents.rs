//! The typed documents (requests, answers, robot models): decoded or an
//! error naming a path; a robot model that decodes is validated.
#![no_main]
use brickplan_shared::format::doc::{self, decode};
use brickplan_shared::format::parse;
use brickplan_shared::mask::robot::RobotModel;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(v) = parse(text) else { return };
    if let Ok(r) = decode::<RobotModel>(v.clone()) {
        let _ = r.validate();
    }
    let _ = decode::<doc::PlanRequest>(v.clone());
    let _ = decode::<doc::TrainRequest>(v.clone());
    let _ = decode::<doc::PlanAnswer>(v.clone());
    let _ = decode::<doc::JobEvent>(v.clone());
    let _ = decode::<doc::CheckReport>(v);
});
