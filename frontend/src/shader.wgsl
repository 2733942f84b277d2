// The 3D view's boxes: instanced, lit by one light, with darkened brick
// edges. Validated natively by frontend/tests/shader.rs (naga).
struct Uniforms { view_proj: mat4x4<f32>, light: vec4<f32> };
@group(0) @binding(0) var<uniform> u: Uniforms;

struct VIn {
    @location(0) pos: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) imin: vec3<f32>,
    @location(3) isize: vec3<f32>,
    @location(4) colour: vec4<f32>,
};
struct VOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) colour: vec4<f32>,
    @location(1) normal: vec3<f32>,
    // The point on the box, in world units from its lower corner, and the
    // box's size: how far the fragment is from the face's edges.
    @location(2) local: vec3<f32>,
    @location(3) size: vec3<f32>,
};

@vertex
fn vs(v: VIn) -> VOut {
    var o: VOut;
    o.clip = u.view_proj * vec4<f32>(v.imin + v.pos * v.isize, 1.0);
    o.colour = v.colour;
    o.normal = v.normal;
    o.local = v.pos * v.isize;
    o.size = v.isize;
    return o;
}

@fragment
fn fs(i: VOut) -> @location(0) vec4<f32> {
    let l = normalize(u.light.xyz);
    let d = max(dot(normalize(i.normal), l), 0.0);
    let up = max(i.normal.z, 0.0) * 0.1;
    let shade = 0.5 + 0.45 * d + up;
    // Brick edges: darken a thin band along each face's border, so that
    // neighbours of one colour stay apart (the band's width is in world
    // units, antialiased over a pixel).
    let to_lo = i.local;
    let to_hi = i.size - i.local;
    let n = abs(i.normal);
    // Distance to the border within the face: the face's own axis is
    // left out.
    let big = vec3<f32>(1e3, 1e3, 1e3);
    let along = select(min(to_lo, to_hi), big, n > vec3<f32>(0.5, 0.5, 0.5));
    let dist = min(min(along.x, along.y), along.z);
    let px = fwidth(dist);
    let edge = 1.0 - smoothstep(0.035, 0.035 + px, dist);
    let rgb = i.colour.rgb * shade * (1.0 - 0.45 * edge);
    return vec4<f32>(rgb, i.colour.a);
}
