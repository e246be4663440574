//! The wgpu renderer behind the 3-D viewport. Each frame's [`FrameBatch`] is drawn into an
//! offscreen multisampled colour + depth target (4× MSAA where the adapter supports it) in
//! the egui-wgpu callback's `prepare`, with one draw call per batch (ground, shadows, every
//! skeleton's bones and joints as instanced capsules, lines, ghosts) and one per glTF
//! character's skinned mesh (linear blend skinning in the vertex shader); `paint` then blits
//! the resolved image into egui's pass.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use eframe::egui_wgpu::{self, wgpu};

use super::batch::{DrawCall, FrameBatch, SkinDraw};
use crate::gltf_asset::SkinnedMesh;

pub(super) const SHADER: &str = include_str!("viewport.wgsl");
pub(super) const BLIT_SHADER: &str = include_str!("blit.wgsl");
pub(super) const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
pub(super) const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Draw calls issued by the last skeleton pass (for tests and benchmarks).
static LAST_DRAW_CALLS: AtomicUsize = AtomicUsize::new(0);

/// Draw calls the GPU was given in the last viewport pass.
pub fn last_draw_calls() -> usize {
    LAST_DRAW_CALLS.load(Ordering::Relaxed)
}

/// The per-frame uniforms (see `Frame` in `viewport.wgsl`).
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct FrameUniform {
    pub view_proj: [[f32; 4]; 4],
    pub eye: [f32; 4],
    pub up: [f32; 4],
    pub light: [f32; 4],
    pub ground_centre: [f32; 4],
    pub ground_a: [f32; 4],
    pub ground_b: [f32; 4],
    pub background: [f32; 4],
}

/// A vertex or instance buffer that grows to fit.
pub(super) struct GrowBuffer {
    buffer: wgpu::Buffer,
    capacity: u64,
    label: &'static str,
}

impl GrowBuffer {
    pub(super) fn new(device: &wgpu::Device, label: &'static str) -> GrowBuffer {
        let capacity = 64 * 1024;
        GrowBuffer {
            buffer: Self::create(device, label, capacity),
            capacity,
            label,
        }
    }

    fn create(device: &wgpu::Device, label: &'static str, size: u64) -> wgpu::Buffer {
        device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    }

    fn write(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, parts: &[&[u8]]) {
        let needed: u64 = parts.iter().map(|p| p.len() as u64).sum();
        if needed > self.capacity {
            self.capacity = needed.next_power_of_two();
            self.buffer = Self::create(device, self.label, self.capacity);
        }
        let mut at = 0;
        for p in parts.iter().filter(|p| !p.is_empty()) {
            queue.write_buffer(&self.buffer, at, p);
            at += p.len() as u64;
        }
    }
}

/// One vertex of a skinned mesh (see `skin_vs` in `viewport.wgsl`).
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub(super) struct SkinVertex {
    position: [f32; 3],
    normal: [f32; 3],
    joints: [u16; 4],
    weights: [f32; 4],
    color: [f32; 4],
}

/// A skinned mesh on the GPU, kept while frames draw it.
struct GpuMesh {
    mesh: Arc<SkinnedMesh>,
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    count: u32,
}

/// The skinned meshes' pipeline, their vertex buffers (uploaded once per mesh) and this
/// frame's joint matrices (every mesh's, one after the other; a draw finds its own from its
/// instance index).
pub(super) struct SkinGpu {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    joints: wgpu::Buffer,
    capacity: u64,
    group: wgpu::BindGroup,
    meshes: Vec<GpuMesh>,
}

impl SkinGpu {
    pub(super) fn new(
        device: &wgpu::Device,
        pipeline: wgpu::RenderPipeline,
        layout: wgpu::BindGroupLayout,
    ) -> SkinGpu {
        let capacity = 64 * 1024;
        let (joints, group) = Self::joint_buffer(device, &layout, capacity);
        SkinGpu {
            pipeline,
            layout,
            joints,
            capacity,
            group,
            meshes: Vec::new(),
        }
    }

    fn joint_buffer(
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        size: u64,
    ) -> (wgpu::Buffer, wgpu::BindGroup) {
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("motion-atlas joint matrices"),
            size,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("motion-atlas joint matrices"),
            layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: buffer.as_entire_binding(),
            }],
        });
        (buffer, group)
    }

    /// Uploads the frame's joint matrices and any mesh not yet on the GPU (meshes no longer
    /// drawn are dropped); returns each skin's first joint matrix.
    fn prepare(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        skins: &[SkinDraw],
    ) -> Vec<u32> {
        use wgpu::util::DeviceExt as _;
        self.meshes
            .retain(|g| skins.iter().any(|s| Arc::ptr_eq(&s.mesh, &g.mesh)));
        for s in skins {
            if self.meshes.iter().any(|g| Arc::ptr_eq(&s.mesh, &g.mesh)) {
                continue;
            }
            let m = &s.mesh;
            let vertices: Vec<SkinVertex> = (0..m.positions.len())
                .map(|i| SkinVertex {
                    position: m.positions[i],
                    normal: m.normals[i],
                    joints: m.joints[i],
                    weights: m.weights[i],
                    color: m.colors[i],
                })
                .collect();
            self.meshes.push(GpuMesh {
                mesh: s.mesh.clone(),
                vertices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("motion-atlas character mesh"),
                    contents: bytemuck::cast_slice(&vertices),
                    usage: wgpu::BufferUsages::VERTEX,
                }),
                indices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("motion-atlas character indices"),
                    contents: bytemuck::cast_slice(&m.indices),
                    usage: wgpu::BufferUsages::INDEX,
                }),
                count: m.indices.len() as u32,
            });
        }
        let mut firsts = Vec::with_capacity(skins.len());
        let mut all: Vec<f32> = Vec::new();
        for s in skins {
            firsts.push((all.len() / 16) as u32);
            all.extend(s.joints.iter().flatten());
        }
        let needed = (all.len() * 4) as u64;
        if needed > self.capacity {
            self.capacity = needed.next_power_of_two();
            (self.joints, self.group) = Self::joint_buffer(device, &self.layout, self.capacity);
        }
        if !all.is_empty() {
            queue.write_buffer(&self.joints, 0, bytemuck::cast_slice(&all));
        }
        firsts
    }

    fn mesh(&self, mesh: &Arc<SkinnedMesh>) -> Option<&GpuMesh> {
        self.meshes.iter().find(|g| Arc::ptr_eq(&g.mesh, mesh))
    }
}

/// The offscreen targets of one viewport size.
pub(super) struct Targets {
    size: [u32; 2],
    msaa: Option<wgpu::TextureView>,
    resolved: wgpu::TextureView,
    depth: wgpu::TextureView,
    blit: wgpu::BindGroup,
}

/// GPU resources, stored in egui-wgpu's callback resources.
pub struct ViewportGpu {
    pub(super) samples: u32,
    pub(super) frame: wgpu::Buffer,
    pub(super) frame_group: wgpu::BindGroup,
    pub(super) ground: wgpu::RenderPipeline,
    pub(super) blobs: wgpu::RenderPipeline,
    pub(super) capsules: wgpu::RenderPipeline,
    pub(super) ghosts: wgpu::RenderPipeline,
    pub(super) lines: wgpu::RenderPipeline,
    pub(super) blit: wgpu::RenderPipeline,
    pub(super) blit_layout: wgpu::BindGroupLayout,
    pub(super) sampler: wgpu::Sampler,
    pub(super) mesh: wgpu::Buffer,
    pub(super) mesh_indices: wgpu::Buffer,
    pub(super) mesh_index_count: u32,
    pub(super) capsule_instances: GrowBuffer,
    pub(super) blob_instances: GrowBuffer,
    pub(super) line_vertices: GrowBuffer,
    pub(super) skin: SkinGpu,
    pub(super) targets: Option<Targets>,
}

impl ViewportGpu {
    fn ensure_targets(&mut self, device: &wgpu::Device, size: [u32; 2]) {
        if self.targets.as_ref().is_some_and(|t| t.size == size) {
            return;
        }
        let texture = |label, format, samples, usage| {
            device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size: wgpu::Extent3d {
                        width: size[0],
                        height: size[1],
                        depth_or_array_layers: 1,
                    },
                    mip_level_count: 1,
                    sample_count: samples,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage,
                    view_formats: &[],
                })
                .create_view(&Default::default())
        };
        let attachment = wgpu::TextureUsages::RENDER_ATTACHMENT;
        let resolved = texture(
            "motion-atlas viewport image",
            COLOR_FORMAT,
            1,
            attachment | wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let msaa = (self.samples > 1).then(|| {
            texture(
                "motion-atlas viewport msaa",
                COLOR_FORMAT,
                self.samples,
                attachment,
            )
        });
        let depth = texture(
            "motion-atlas viewport depth",
            DEPTH_FORMAT,
            self.samples,
            attachment,
        );
        let blit = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("motion-atlas blit"),
            layout: &self.blit_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&resolved),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(&self.sampler),
                },
            ],
        });
        self.targets = Some(Targets {
            size,
            msaa,
            resolved,
            depth,
            blit,
        });
    }
}

/// One frame of the viewport for the paint callback.
pub struct ViewportCallback {
    pub batch: Arc<FrameBatch>,
    pub uniform: FrameUniform,
    /// The viewport's size in points.
    pub size: egui::Vec2,
}

impl egui_wgpu::CallbackTrait for ViewportCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        screen: &egui_wgpu::ScreenDescriptor,
        encoder: &mut wgpu::CommandEncoder,
        resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        let Some(gpu) = resources.get_mut::<ViewportGpu>() else {
            return Vec::new();
        };
        let px = |v: f32| ((v * screen.pixels_per_point).round() as u32).clamp(1, 8192);
        gpu.ensure_targets(device, [px(self.size.x), px(self.size.y)]);
        queue.write_buffer(&gpu.frame, 0, bytemuck::bytes_of(&self.uniform));
        let b = &self.batch;
        gpu.capsule_instances.write(
            device,
            queue,
            &[
                bytemuck::cast_slice(&b.capsules),
                bytemuck::cast_slice(&b.ghosts),
            ],
        );
        gpu.blob_instances
            .write(device, queue, &[bytemuck::cast_slice(&b.blobs)]);
        gpu.line_vertices
            .write(device, queue, &[bytemuck::cast_slice(&b.lines)]);
        let first_joints = gpu.skin.prepare(device, queue, &b.skins);
        let Some(t) = &gpu.targets else {
            return Vec::new();
        };
        let [r, g, bl, _] = self.uniform.background;
        let (view, resolve_target) = match &t.msaa {
            Some(msaa) => (msaa, Some(&t.resolved)),
            None => (&t.resolved, None),
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("motion-atlas skeletons"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: r as f64,
                        g: g as f64,
                        b: bl as f64,
                        a: 1.0,
                    }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &t.depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, &gpu.frame_group, &[]);
        let opaque = b.capsules.len() as u32;
        let calls = b.draw_calls();
        for call in &calls {
            match *call {
                DrawCall::Ground => {
                    pass.set_pipeline(&gpu.ground);
                    pass.draw(0..4, 0..1);
                }
                DrawCall::Blobs(n) => {
                    pass.set_pipeline(&gpu.blobs);
                    pass.set_vertex_buffer(0, gpu.blob_instances.buffer.slice(..));
                    pass.draw(0..4, 0..n);
                }
                DrawCall::Capsules(n) | DrawCall::Ghosts(n) => {
                    let (pipeline, first) = match call {
                        DrawCall::Capsules(_) => (&gpu.capsules, 0),
                        _ => (&gpu.ghosts, opaque),
                    };
                    pass.set_pipeline(pipeline);
                    pass.set_vertex_buffer(0, gpu.mesh.slice(..));
                    pass.set_vertex_buffer(1, gpu.capsule_instances.buffer.slice(..));
                    pass.set_index_buffer(gpu.mesh_indices.slice(..), wgpu::IndexFormat::Uint32);
                    pass.draw_indexed(0..gpu.mesh_index_count, 0, first..first + n);
                }
                DrawCall::Skin(i) => {
                    let Some(m) = gpu.skin.mesh(&b.skins[i].mesh) else {
                        continue;
                    };
                    let first = first_joints[i];
                    pass.set_pipeline(&gpu.skin.pipeline);
                    pass.set_bind_group(1, &gpu.skin.group, &[]);
                    pass.set_vertex_buffer(0, m.vertices.slice(..));
                    pass.set_index_buffer(m.indices.slice(..), wgpu::IndexFormat::Uint32);
                    pass.draw_indexed(0..m.count, 0, first..first + 1);
                }
                DrawCall::Lines(n) => {
                    pass.set_pipeline(&gpu.lines);
                    pass.set_vertex_buffer(0, gpu.line_vertices.buffer.slice(..));
                    pass.draw(0..n, 0..1);
                }
            }
        }
        LAST_DRAW_CALLS.store(calls.len(), Ordering::Relaxed);
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        resources: &egui_wgpu::CallbackResources,
    ) {
        let Some(gpu) = resources.get::<ViewportGpu>() else {
            return;
        };
        let Some(t) = &gpu.targets else { return };
        pass.set_pipeline(&gpu.blit);
        pass.set_bind_group(0, &t.blit, &[]);
        pass.draw(0..3, 0..1);
    }
}
