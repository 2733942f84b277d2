//! The 3D view's WGSL shader parses, validates and translates to GLSL ES
//! 3.0 (what WebGL2 runs) natively, so that a shader error fails `cargo
//! test` rather than leaving the page's view blank.

use naga::back::glsl;
use naga::valid::{Capabilities, ValidationFlags, Validator};

const SHADER: &str = include_str!("../src/shader.wgsl");

#[test]
fn the_box_shader_validates_and_translates_for_webgl2() {
    let module = naga::front::wgsl::parse_str(SHADER).expect("the shader parses");
    let info = Validator::new(ValidationFlags::all(), Capabilities::empty())
        .validate(&module)
        .expect("the shader validates");
    for (stage, entry) in [
        (naga::ShaderStage::Vertex, "vs"),
        (naga::ShaderStage::Fragment, "fs"),
    ] {
        let mut out = String::new();
        let options = glsl::Options {
            version: glsl::Version::Embedded {
                version: 300,
                is_webgl: true,
            },
            ..glsl::Options::default()
        };
        let pipeline = glsl::PipelineOptions {
            shader_stage: stage,
            entry_point: entry.into(),
            multiview: None,
        };
        let mut w = glsl::Writer::new(
            &mut out,
            &module,
            &info,
            &options,
            &pipeline,
            naga::proc::BoundsCheckPolicies::default(),
        )
        .expect("a GLSL writer");
        w.write().expect("the shader translates to GLSL ES 3.0");
        assert!(out.contains("void main()"), "{out}");
    }
    // The brick edges are drawn from the fragment's distance to the face's
    // border.
    assert!(SHADER.contains("fwidth(dist)"));
}
