// The blit of the viewport's resolved offscreen image into egui's pass (gamma-space in; the
// target's encoding out).

fn to_linear(c: vec3<f32>) -> vec3<f32> { return pow(max(c, vec3<f32>(0.0)), vec3<f32>(2.2)); }


@group(0) @binding(0) var image: texture_2d<f32>;
@group(0) @binding(1) var image_sampler: sampler;

struct BlitOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
};

@vertex
fn blit_vs(@builtin(vertex_index) i: u32) -> BlitOut {
    // One triangle covering the viewport.
    let p = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    var o: BlitOut;
    o.clip = vec4<f32>(p * 2.0 - 1.0, 0.0, 1.0);
    o.uv = vec2<f32>(p.x, 1.0 - p.y);
    return o;
}

@fragment
fn blit_fs(i: BlitOut) -> @location(0) vec4<f32> {
    let c = textureSample(image, image_sampler, i.uv);
    if (SRGB_TARGET) {
        return vec4<f32>(to_linear(c.rgb), c.a);
    }
    return c;
}
