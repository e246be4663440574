//! The viewport's GPU pipelines, created once when the app starts with a wgpu renderer:
//! ground, shadows, capsules (opaque and translucent), lines, and the blit into egui's pass;
//! and the unit capsule mesh every bone and joint instance draws.

use eframe::egui_wgpu::{self, wgpu};
use wgpu::util::DeviceExt as _;

use super::batch::{Blob, Capsule, LineVertex};
use super::render::{
    BLIT_SHADER, COLOR_FORMAT, DEPTH_FORMAT, FrameUniform, GrowBuffer, SHADER, SkinGpu, SkinVertex,
    ViewportGpu,
};

/// A unit capsule: a sphere split at its equator, `end` 0 for the lower half (at `a`) and
/// 1 for the upper half (at `b`); the equator is doubled, which makes the side.
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub(super) struct MeshVertex {
    local: [f32; 3],
    end: f32,
}

fn capsule_mesh(rings_per_half: u32, segments: u32) -> (Vec<MeshVertex>, Vec<u32>) {
    let mut vertices = Vec::new();
    let half = std::f32::consts::FRAC_PI_2;
    for (end, from) in [(0.0, -half), (1.0, 0.0)] {
        for i in 0..=rings_per_half {
            let theta = from + half * i as f32 / rings_per_half as f32;
            let (y, r) = (theta.sin(), theta.cos());
            for s in 0..=segments {
                let phi = std::f32::consts::TAU * s as f32 / segments as f32;
                vertices.push(MeshVertex {
                    local: [r * phi.cos(), y, r * phi.sin()],
                    end,
                });
            }
        }
    }
    let rings = 2 * (rings_per_half + 1);
    let row = segments + 1;
    let mut indices = Vec::new();
    for ring in 0..rings - 1 {
        for s in 0..segments {
            let (p, q) = (ring * row + s, (ring + 1) * row + s);
            indices.extend_from_slice(&[p, q, p + 1, p + 1, q, q + 1]);
        }
    }
    (vertices, indices)
}

struct PipelineSpec<'a> {
    label: &'static str,
    layout: &'a wgpu::PipelineLayout,
    vs: &'static str,
    fs: &'static str,
    buffers: &'a [Option<wgpu::VertexBufferLayout<'a>>],
    topology: wgpu::PrimitiveTopology,
    blend: wgpu::BlendState,
    depth_write: bool,
}

/// Creates the pipelines once, when the app starts with a wgpu renderer.
pub fn install(render_state: &egui_wgpu::RenderState) {
    let device = &render_state.device;
    let factory = PipelineFactory {
        device,
        module: device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("motion-atlas viewport"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        }),
        samples: sample_count(render_state),
    };
    let frame = FrameBinding::new(device);
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("motion-atlas viewport"),
        bind_group_layouts: &[Some(&frame.layout)],
        immediate_size: 0,
    });
    let scene = ScenePipelines::new(&factory, &layout);
    let skin = skin_gpu(&factory, &frame.layout);
    let (blit, blit_layout) = blit_pipeline(device, render_state.target_format);
    let (mesh_vertices, mesh_indices) = capsule_mesh(6, 16);
    let mesh = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("motion-atlas capsule mesh"),
        contents: bytemuck::cast_slice(&mesh_vertices),
        usage: wgpu::BufferUsages::VERTEX,
    });
    let mesh_index_count = mesh_indices.len() as u32;
    let mesh_indices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("motion-atlas capsule indices"),
        contents: bytemuck::cast_slice(&mesh_indices),
        usage: wgpu::BufferUsages::INDEX,
    });
    let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("motion-atlas viewport image"),
        ..Default::default()
    });
    let gpu = ViewportGpu {
        samples: factory.samples,
        frame: frame.buffer,
        frame_group: frame.group,
        ground: scene.ground,
        blobs: scene.blobs,
        capsules: scene.capsules,
        ghosts: scene.ghosts,
        lines: scene.lines,
        blit,
        blit_layout,
        sampler,
        mesh,
        mesh_indices,
        mesh_index_count,
        capsule_instances: GrowBuffer::new(device, "motion-atlas capsule instances"),
        blob_instances: GrowBuffer::new(device, "motion-atlas shadow instances"),
        line_vertices: GrowBuffer::new(device, "motion-atlas line vertices"),
        skin,
        targets: None,
    };
    render_state.renderer.write().callback_resources.insert(gpu);
}

/// 4× multisampling where the adapter offers it for both the colour and the depth format.
fn sample_count(render_state: &egui_wgpu::RenderState) -> u32 {
    let supports = |format| {
        render_state
            .adapter
            .get_texture_format_features(format)
            .flags
            .sample_count_supported(4)
    };
    if supports(COLOR_FORMAT) && supports(DEPTH_FORMAT) {
        4
    } else {
        1
    }
}

/// The per-frame uniform (camera and light) every pipeline reads at group 0.
struct FrameBinding {
    buffer: wgpu::Buffer,
    layout: wgpu::BindGroupLayout,
    group: wgpu::BindGroup,
}

impl FrameBinding {
    fn new(device: &wgpu::Device) -> FrameBinding {
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("motion-atlas frame"),
            size: std::mem::size_of::<FrameUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("motion-atlas frame"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("motion-atlas frame"),
            layout: &layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: buffer.as_entire_binding(),
            }],
        });
        FrameBinding {
            buffer,
            layout,
            group,
        }
    }
}

/// Makes the viewport's render pipelines: one shader module, the offscreen target's formats
/// and sample count, what differs per pipeline in a [`PipelineSpec`].
struct PipelineFactory<'a> {
    device: &'a wgpu::Device,
    module: wgpu::ShaderModule,
    samples: u32,
}

impl PipelineFactory<'_> {
    fn make(&self, spec: PipelineSpec<'_>) -> wgpu::RenderPipeline {
        self.device
            .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(spec.label),
                layout: Some(spec.layout),
                vertex: wgpu::VertexState {
                    module: &self.module,
                    entry_point: Some(spec.vs),
                    compilation_options: Default::default(),
                    buffers: spec.buffers,
                },
                primitive: wgpu::PrimitiveState {
                    topology: spec.topology,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(spec.depth_write),
                    depth_compare: Some(wgpu::CompareFunction::LessEqual),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState {
                    count: self.samples,
                    ..Default::default()
                },
                fragment: Some(wgpu::FragmentState {
                    module: &self.module,
                    entry_point: Some(spec.fs),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: COLOR_FORMAT,
                        blend: Some(spec.blend),
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
    }
}

/// The pipelines of the scene itself: ground, blob shadows, capsules (opaque and
/// translucent ghosts) and lines.
struct ScenePipelines {
    ground: wgpu::RenderPipeline,
    blobs: wgpu::RenderPipeline,
    capsules: wgpu::RenderPipeline,
    ghosts: wgpu::RenderPipeline,
    lines: wgpu::RenderPipeline,
}

impl ScenePipelines {
    fn new(factory: &PipelineFactory<'_>, layout: &wgpu::PipelineLayout) -> ScenePipelines {
        let capsule_attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32];
        let instance_attributes = wgpu::vertex_attr_array![
            2 => Float32x3, 3 => Float32, 4 => Float32x3, 5 => Float32, 6 => Float32x4
        ];
        let capsule_buffers = [
            Some(wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<MeshVertex>() as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &capsule_attributes,
            }),
            Some(wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<Capsule>() as u64,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &instance_attributes,
            }),
        ];
        let blob_attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32, 2 => Float32];
        let blob_buffers = [Some(wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<Blob>() as u64,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes: &blob_attributes,
        })];
        let line_attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x4];
        let line_buffers = [Some(wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<LineVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &line_attributes,
        })];
        let capsules = |label, blend, depth_write| {
            factory.make(PipelineSpec {
                label,
                layout,
                vs: "capsule_vs",
                fs: "capsule_fs",
                buffers: &capsule_buffers,
                topology: wgpu::PrimitiveTopology::TriangleList,
                blend,
                depth_write,
            })
        };
        ScenePipelines {
            ground: factory.make(PipelineSpec {
                label: "motion-atlas ground",
                layout,
                vs: "ground_vs",
                fs: "ground_fs",
                buffers: &[],
                topology: wgpu::PrimitiveTopology::TriangleStrip,
                blend: wgpu::BlendState::REPLACE,
                depth_write: true,
            }),
            blobs: factory.make(PipelineSpec {
                label: "motion-atlas shadows",
                layout,
                vs: "blob_vs",
                fs: "blob_fs",
                buffers: &blob_buffers,
                topology: wgpu::PrimitiveTopology::TriangleStrip,
                blend: DARKEN,
                depth_write: false,
            }),
            capsules: capsules("motion-atlas bones", wgpu::BlendState::REPLACE, true),
            ghosts: capsules(
                "motion-atlas ghosts",
                wgpu::BlendState::ALPHA_BLENDING,
                false,
            ),
            lines: factory.make(PipelineSpec {
                label: "motion-atlas lines",
                layout,
                vs: "line_vs",
                fs: "line_fs",
                buffers: &line_buffers,
                topology: wgpu::PrimitiveTopology::LineList,
                blend: wgpu::BlendState::ALPHA_BLENDING,
                depth_write: false,
            }),
        }
    }
}

/// The shadow darkens what is below it: dst × (1 − alpha).
const DARKEN: wgpu::BlendState = wgpu::BlendState {
    color: wgpu::BlendComponent {
        src_factor: wgpu::BlendFactor::Zero,
        dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
        operation: wgpu::BlendOperation::Add,
    },
    alpha: wgpu::BlendComponent {
        src_factor: wgpu::BlendFactor::Zero,
        dst_factor: wgpu::BlendFactor::One,
        operation: wgpu::BlendOperation::Add,
    },
};

/// Skinned meshes: their pipeline, with the joint matrices in a storage buffer (group 1).
fn skin_gpu(factory: &PipelineFactory<'_>, frame_layout: &wgpu::BindGroupLayout) -> SkinGpu {
    let device = factory.device;
    let skin_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("motion-atlas joint matrices"),
        entries: &[wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::VERTEX,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only: true },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        }],
    });
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("motion-atlas skinned meshes"),
        bind_group_layouts: &[Some(frame_layout), Some(&skin_layout)],
        immediate_size: 0,
    });
    let attributes = wgpu::vertex_attr_array![
        0 => Float32x3, 1 => Float32x3, 2 => Uint16x4, 3 => Float32x4, 4 => Float32x4
    ];
    let buffers = [Some(wgpu::VertexBufferLayout {
        array_stride: std::mem::size_of::<SkinVertex>() as u64,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &attributes,
    })];
    let pipeline = factory.make(PipelineSpec {
        label: "motion-atlas skinned meshes",
        layout: &pipeline_layout,
        vs: "skin_vs",
        fs: "capsule_fs",
        buffers: &buffers,
        topology: wgpu::PrimitiveTopology::TriangleList,
        blend: wgpu::BlendState::REPLACE,
        depth_write: true,
    });
    SkinGpu::new(device, pipeline, skin_layout)
}

fn blit_pipeline(
    device: &wgpu::Device,
    target: wgpu::TextureFormat,
) -> (wgpu::RenderPipeline, wgpu::BindGroupLayout) {
    let source = BLIT_SHADER.replace(
        "SRGB_TARGET",
        if target.is_srgb() { "true" } else { "false" },
    );
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("motion-atlas blit"),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("motion-atlas blit"),
        entries: &[
            wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: true },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            },
            wgpu::BindGroupLayoutEntry {
                binding: 1,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                count: None,
            },
        ],
    });
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("motion-atlas blit"),
        bind_group_layouts: &[Some(&layout)],
        immediate_size: 0,
    });
    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("motion-atlas blit"),
        layout: Some(&pipeline_layout),
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("blit_vs"),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: None,
        multisample: wgpu::MultisampleState::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("blit_fs"),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: target,
                blend: Some(wgpu::BlendState::REPLACE),
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    });
    (pipeline, layout)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_capsule_mesh_is_closed_and_indexed_in_range() {
        let (v, i) = capsule_mesh(6, 16);
        assert_eq!(i.len() % 3, 0);
        assert!(i.iter().all(|&k| (k as usize) < v.len()));
        // Every vertex is on the unit sphere, the lower half at `a`, the upper at `b`.
        for m in &v {
            let r = m.local.iter().map(|x| x * x).sum::<f32>().sqrt();
            assert!((r - 1.0).abs() < 1e-5);
            assert!(if m.end == 0.0 {
                m.local[1] <= 1e-6
            } else {
                m.local[1] >= -1e-6
            });
        }
    }
}
