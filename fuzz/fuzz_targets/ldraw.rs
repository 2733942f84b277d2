//! LDraw models imported (`.ldr`, `.mpd` with sub-models): a model or an
//! error, never a panic; what imports is a consistent model.
#![no_main]
use brickplan_shared::brick::Library;
use brickplan_shared::format::ldraw;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let lib = Library::standard();
    for skip in [false, true] {
        if let Ok(m) = ldraw::import(text, &lib, skip) {
            // Every brick lies in the shape; the steps cover the plan.
            let cells: usize = m
                .plan
                .steps
                .iter()
                .map(|p| p.footprint(&lib).area() as usize)
                .sum();
            assert_eq!(cells, m.shape.voxels.len());
            assert_eq!(m.steps.last().map(|r| r.end), Some(m.plan.steps.len()));
            assert_eq!(m.lines.len(), m.plan.steps.len());
        }
    }
});
