// The viewport's shaders: ground with grid, blob shadows, shaded capsules (bones and joints),
// skinned character meshes, lines, and the blit of the multisampled offscreen image into egui's pass.
//
// Colours in and out are gamma-space (as egui's); lighting is computed in linear space.

struct Frame {
    view_proj: mat4x4<f32>,
    eye: vec4<f32>,
    up: vec4<f32>,
    // Direction towards the key light.
    light: vec4<f32>,
    // Ground centre (xyz) and half-size (w).
    ground_centre: vec4<f32>,
    // Ground axis a (xyz) and grid spacing (w).
    ground_a: vec4<f32>,
    // Ground axis b (xyz) and the lift of shadows above the ground (w).
    ground_b: vec4<f32>,
    background: vec4<f32>,
};
@group(0) @binding(0) var<uniform> frame: Frame;

fn to_linear(c: vec3<f32>) -> vec3<f32> { return pow(max(c, vec3<f32>(0.0)), vec3<f32>(2.2)); }
fn to_gamma(c: vec3<f32>) -> vec3<f32> { return pow(max(c, vec3<f32>(0.0)), vec3<f32>(1.0 / 2.2)); }

fn corner(i: u32) -> vec2<f32> {
    // Triangle strip of a unit square.
    return vec2<f32>(f32(i & 1u) * 2.0 - 1.0, f32((i >> 1u) & 1u) * 2.0 - 1.0);
}

// ---- ground -------------------------------------------------------------------------------

struct GroundOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
};

@vertex
fn ground_vs(@builtin(vertex_index) i: u32) -> GroundOut {
    let c = corner(i);
    let world = frame.ground_centre.xyz
        + (frame.ground_a.xyz * c.x + frame.ground_b.xyz * c.y) * frame.ground_centre.w;
    var o: GroundOut;
    o.clip = frame.view_proj * vec4<f32>(world, 1.0);
    o.world = world;
    return o;
}

fn grid_line(x: f32) -> f32 {
    let w = max(fwidth(x), 1e-6);
    let d = abs(fract(x - 0.5) - 0.5) / w;
    return 1.0 - min(d, 1.0);
}

@fragment
fn ground_fs(i: GroundOut) -> @location(0) vec4<f32> {
    let s = frame.ground_a.w;
    let u = dot(i.world, frame.ground_a.xyz) / s;
    let v = dot(i.world, frame.ground_b.xyz) / s;
    let line = max(grid_line(u), grid_line(v));
    let base = vec3<f32>(0.25, 0.26, 0.28);
    let grid = vec3<f32>(0.40, 0.41, 0.44);
    var c = mix(base, grid, line * 0.85);
    let r = length(i.world - frame.ground_centre.xyz) / frame.ground_centre.w;
    c = mix(c, frame.background.rgb, smoothstep(0.55, 1.0, r));
    return vec4<f32>(c, 1.0);
}

// ---- blob shadows -------------------------------------------------------------------------

struct BlobOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) local: vec2<f32>,
    @location(1) strength: f32,
};

@vertex
fn blob_vs(
    @builtin(vertex_index) i: u32,
    @location(0) centre: vec3<f32>,
    @location(1) radius: f32,
    @location(2) strength: f32,
) -> BlobOut {
    let c = corner(i);
    let world = centre + (frame.ground_a.xyz * c.x + frame.ground_b.xyz * c.y) * radius;
    var o: BlobOut;
    o.clip = frame.view_proj * vec4<f32>(world, 1.0);
    o.local = c;
    o.strength = strength;
    return o;
}

@fragment
fn blob_fs(i: BlobOut) -> @location(0) vec4<f32> {
    let d = length(i.local);
    let falloff = 1.0 - smoothstep(0.15, 1.0, d);
    // Multiplies the ground by (1 - alpha): see the blend state.
    return vec4<f32>(0.0, 0.0, 0.0, i.strength * falloff);
}

// ---- capsules -----------------------------------------------------------------------------

struct CapsuleOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) world: vec3<f32>,
    @location(2) color: vec4<f32>,
};

@vertex
fn capsule_vs(
    @location(0) local: vec3<f32>,
    @location(1) end: f32,
    @location(2) a: vec3<f32>,
    @location(3) radius_a: f32,
    @location(4) b: vec3<f32>,
    @location(5) radius_b: f32,
    @location(6) color: vec4<f32>,
) -> CapsuleOut {
    let axis = b - a;
    let len = length(axis);
    var y = vec3<f32>(0.0, 1.0, 0.0);
    if (len > 1e-6) { y = axis / len; }
    var helper = vec3<f32>(1.0, 0.0, 0.0);
    if (abs(y.x) > 0.9) { helper = vec3<f32>(0.0, 0.0, 1.0); }
    let x = normalize(cross(helper, y));
    let z = cross(y, x);
    let r = mix(radius_a, radius_b, end);
    let centre = mix(a, b, end);
    let world = centre + (x * local.x + y * local.y + z * local.z) * r;
    // The side of a tapered capsule leans towards the wide end.
    var slope = 0.0;
    if (len > 1e-6) { slope = (radius_a - radius_b) / len; }
    let radial = length(local.xz);
    let n = normalize(x * local.x + z * local.z + y * (local.y + slope * radial));
    var o: CapsuleOut;
    o.clip = frame.view_proj * vec4<f32>(world, 1.0);
    o.normal = n;
    o.world = world;
    o.color = color;
    return o;
}

fn shade(albedo: vec3<f32>, n: vec3<f32>, world: vec3<f32>) -> vec3<f32> {
    let l = normalize(frame.light.xyz);
    let v = normalize(frame.eye.xyz - world);
    let up = frame.up.xyz;
    // Hemisphere ambient: sky above, a warm bounce from the ground below.
    let sky = vec3<f32>(0.52, 0.56, 0.66);
    let bounce = vec3<f32>(0.20, 0.18, 0.16);
    let ambient = mix(bounce, sky, 0.5 + 0.5 * dot(n, up));
    let diffuse = max(dot(n, l), 0.0);
    let h = normalize(l + v);
    let specular = pow(max(dot(n, h), 0.0), 40.0) * 0.35;
    let rim = pow(1.0 - max(dot(n, v), 0.0), 3.0) * 0.12;
    let lin = to_linear(albedo);
    return lin * (ambient * 0.75 + vec3<f32>(diffuse * 0.85)) + vec3<f32>(specular + rim);
}

@fragment
fn capsule_fs(i: CapsuleOut) -> @location(0) vec4<f32> {
    let c = shade(i.color.rgb, normalize(i.normal), i.world);
    return vec4<f32>(to_gamma(c), i.color.a);
}

// ---- skinned meshes -----------------------------------------------------------------------

// Every skinned mesh's joint matrices this frame; a draw's first is its instance index.
@group(1) @binding(0) var<storage, read> joint_matrices: array<mat4x4<f32>>;

// Linear blend skinning: up to four joints per vertex, their matrices (world from bind space)
// weighted.
@vertex
fn skin_vs(
    @builtin(instance_index) first: u32,
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) joints: vec4<u32>,
    @location(3) weights: vec4<f32>,
    @location(4) color: vec4<f32>,
) -> CapsuleOut {
    let m = joint_matrices[first + joints.x] * weights.x
        + joint_matrices[first + joints.y] * weights.y
        + joint_matrices[first + joints.z] * weights.z
        + joint_matrices[first + joints.w] * weights.w;
    let world = (m * vec4<f32>(position, 1.0)).xyz;
    var o: CapsuleOut;
    o.clip = frame.view_proj * vec4<f32>(world, 1.0);
    o.normal = normalize((m * vec4<f32>(normal, 0.0)).xyz);
    o.world = world;
    o.color = color;
    return o;
}

// ---- lines --------------------------------------------------------------------------------

struct LineOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec4<f32>,
};

@vertex
fn line_vs(@location(0) position: vec3<f32>, @location(1) color: vec4<f32>) -> LineOut {
    var o: LineOut;
    o.clip = frame.view_proj * vec4<f32>(position, 1.0);
    o.color = color;
    return o;
}

@fragment
fn line_fs(i: LineOut) -> @location(0) vec4<f32> { return i.color; }

