use brickplan_shared::format::{
    library::read_library,
    parse,
    plan::{read_plan, structure_assembly},
};
use brickplan_shared::stability::Analyzer;
#[test]
fn dbg() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/reference/");
    let read = |f: &str| parse(&std::fs::read_to_string(format!("{root}{f}")).unwrap()).unwrap();
    let lib = read_library(&read("stablelego_lego_library.json"))
        .unwrap()
        .library;
    for n in [3, 4] {
        let plan = read_plan(&read(&format!("stablelego_object_{n}.layout.json")), &lib).unwrap();
        let asm = structure_assembly(&plan, &lib).unwrap();
        let mut a = Analyzer::new().analyse(&asm);
        for _ in 0..100 {
            a = Analyzer::new().analyse(&asm);
        }
        eprintln!("solves {}", a.lp_solves);
    }
}
