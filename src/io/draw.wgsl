// Frame drawing (a render pass, not a compute pass): every shape is a capsule — the points
// within [r_in, r_out] of a segment a–b, in pixels — drawn as one instanced quad. Disks have
// a = b and r_in = 0; rings a = b and r_in > 0; lines a ≠ b. With radii.z = 1 the shape is the
// axis-aligned rectangle with corners a and b instead (gas overlay cells). Mirror:
// src/io/render.rs (Canvas).

struct Shape {
    @location(0) ab: vec4<f32>,
    @location(1) radii: vec4<f32>,
    @location(2) colour: vec4<f32>,
}

struct Size {
    w: f32,
    h: f32,
    _pad0: f32,
    _pad1: f32,
}

@group(0) @binding(0) var<uniform> size: Size;

struct Varyings {
    @builtin(position) pos: vec4<f32>,
    @location(0) ab: vec4<f32>,
    @location(1) radii: vec4<f32>,
    @location(2) colour: vec4<f32>,
}

@vertex
fn vs(@builtin(vertex_index) v: u32, shape: Shape) -> Varyings {
    let r = shape.radii.x + 1.0;
    let lo = min(shape.ab.xy, shape.ab.zw) - vec2<f32>(r, r);
    let hi = max(shape.ab.xy, shape.ab.zw) + vec2<f32>(r, r);
    // two triangles over the bounding box
    var corner = array<vec2<f32>, 6>(vec2<f32>(0.0, 0.0), vec2<f32>(1.0, 0.0), vec2<f32>(0.0, 1.0), vec2<f32>(1.0, 0.0), vec2<f32>(1.0, 1.0), vec2<f32>(0.0, 1.0));
    let p = lo + (hi - lo) * corner[v];
    var out: Varyings;
    out.pos = vec4<f32>(p.x / size.w * 2.0 - 1.0, 1.0 - p.y / size.h * 2.0, 0.0, 1.0);
    out.ab = shape.ab;
    out.radii = shape.radii;
    out.colour = shape.colour;
    return out;
}

@fragment
fn fs(in: Varyings) -> @location(0) vec4<f32> {
    // in.pos.xy is the pixel centre
    let p = in.pos.xy;
    let a = in.ab.xy;
    let b = in.ab.zw;
    if (in.radii.z > 0.5) {
        // the CPU fills pixels round(a) ≤ pixel < round(b)
        if (p.x < round(a.x) || p.x >= round(b.x) || p.y < round(a.y) || p.y >= round(b.y)) {
            discard;
        }
        return in.colour;
    }
    let ab = b - a;
    let len2 = dot(ab, ab);
    var s = 0.0;
    if (len2 > 0.0) {
        s = clamp(dot(p - a, ab) / len2, 0.0, 1.0);
    }
    let d = length(p - (a + s * ab));
    if (d > in.radii.x || d < in.radii.y) {
        discard;
    }
    return in.colour;
}
