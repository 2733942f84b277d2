//! The 3D view's GPU side: one instanced draw of shaded boxes with depth,
//! inside egui's render pass (an `egui_wgpu` paint callback). The boxes come
//! from [`crate::scene`]; they are uploaded only when the scene changes.
//! Opaque boxes write depth; ghosts are blended on top without writing it.

use std::sync::Arc;

use eframe::egui;
use eframe::egui_wgpu::{self, wgpu};

use crate::camera::Mat4;
use crate::scene::BoxInstance;

/// The depth format the app asks eframe for (`WebOptions::depth_buffer = 24`).
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth24Plus;

/// The box shader (WGSL; `tests/shader.rs` validates it natively).
const SHADER: &str = include_str!("shader.wgsl");

/// A unit cube: 36 vertices of (position, normal).
fn cube() -> Vec<[f32; 6]> {
    let faces: [([f32; 3], [[f32; 3]; 4]); 6] = [
        (
            [1.0, 0.0, 0.0],
            [[1., 0., 0.], [1., 1., 0.], [1., 1., 1.], [1., 0., 1.]],
        ),
        (
            [-1.0, 0.0, 0.0],
            [[0., 1., 0.], [0., 0., 0.], [0., 0., 1.], [0., 1., 1.]],
        ),
        (
            [0.0, 1.0, 0.0],
            [[1., 1., 0.], [0., 1., 0.], [0., 1., 1.], [1., 1., 1.]],
        ),
        (
            [0.0, -1.0, 0.0],
            [[0., 0., 0.], [1., 0., 0.], [1., 0., 1.], [0., 0., 1.]],
        ),
        (
            [0.0, 0.0, 1.0],
            [[0., 0., 1.], [1., 0., 1.], [1., 1., 1.], [0., 1., 1.]],
        ),
        (
            [0.0, 0.0, -1.0],
            [[0., 1., 0.], [1., 1., 0.], [1., 0., 0.], [0., 0., 0.]],
        ),
    ];
    let mut v = Vec::with_capacity(36);
    for (n, q) in faces {
        for i in [0, 1, 2, 0, 2, 3] {
            v.push([q[i][0], q[i][1], q[i][2], n[0], n[1], n[2]]);
        }
    }
    v
}

/// The GPU objects, kept in egui's callback resources.
pub struct Renderer {
    opaque: wgpu::RenderPipeline,
    ghost: wgpu::RenderPipeline,
    vertices: wgpu::Buffer,
    uniforms: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    instances: wgpu::Buffer,
    capacity: usize,
    generation: u64,
    solid: u32,
    total: u32,
    overlay: wgpu::Buffer,
    overlay_count: u32,
}

/// Boxes drawn over the scene each frame (the hover marker), at most this many.
pub const MAX_OVERLAY: usize = 64;

impl Renderer {
    /// Creates the pipelines for the surface format `target`, and registers
    /// the renderer with egui's wgpu state.
    pub fn install(rs: &egui_wgpu::RenderState) {
        let device = &rs.device;
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("boxes"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        let bgl = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("boxes uniforms"),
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
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("boxes"),
            bind_group_layouts: &[&bgl],
            push_constant_ranges: &[],
        });
        let vertex_layouts = [
            wgpu::VertexBufferLayout {
                array_stride: 24,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3],
            },
            wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<BoxInstance>() as u64,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &wgpu::vertex_attr_array![2 => Float32x3, 3 => Float32x3, 4 => Float32x4],
            },
        ];
        let pipeline = |label: &str, write_depth: bool| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs"),
                    compilation_options: Default::default(),
                    buffers: &vertex_layouts,
                },
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some("fs"),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: rs.target_format,
                        blend: Some(wgpu::BlendState::ALPHA_BLENDING),
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                // The cube's faces wind counter-clockwise seen from outside.
                primitive: wgpu::PrimitiveState {
                    cull_mode: Some(wgpu::Face::Back),
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: write_depth,
                    depth_compare: wgpu::CompareFunction::Less,
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState::default(),
                multiview: None,
                cache: None,
            })
        };
        let opaque = pipeline("boxes opaque", true);
        let ghost = pipeline("boxes ghost", false);
        let cube = cube();
        let vertices = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cube"),
            size: (cube.len() * 24) as u64,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        rs.queue
            .write_buffer(&vertices, 0, bytemuck::cast_slice(&cube));
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("uniforms"),
            size: 80,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("uniforms"),
            layout: &bgl,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: uniforms.as_entire_binding(),
            }],
        });
        let capacity = 1024;
        let instances = Self::instance_buffer(device, capacity);
        let overlay = Self::instance_buffer(device, MAX_OVERLAY);
        rs.renderer.write().callback_resources.insert(Renderer {
            opaque,
            ghost,
            vertices,
            uniforms,
            bind_group,
            instances,
            capacity,
            generation: u64::MAX,
            solid: 0,
            total: 0,
            overlay,
            overlay_count: 0,
        });
    }

    fn instance_buffer(device: &wgpu::Device, capacity: usize) -> wgpu::Buffer {
        device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("instances"),
            size: (capacity * std::mem::size_of::<BoxInstance>()) as u64,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    }
}

/// The boxes to draw, shared with the paint callback.
#[derive(Clone)]
pub struct Frame {
    /// Boxes, opaque ones first.
    pub boxes: Arc<Vec<BoxInstance>>,
    /// How many of them are opaque.
    pub solid: usize,
    /// Changes whenever `boxes` does (uploads happen only then).
    pub generation: u64,
    /// The camera's view-projection matrix.
    pub view_proj: Mat4,
    /// See-through boxes drawn on top this frame (uploaded every frame).
    pub overlay: Vec<BoxInstance>,
}

impl egui_wgpu::CallbackTrait for Frame {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen: &egui_wgpu::ScreenDescriptor,
        _encoder: &mut wgpu::CommandEncoder,
        resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        let Some(r) = resources.get_mut::<Renderer>() else {
            return Vec::new();
        };
        let mut u = [0f32; 20];
        for (c, col) in self.view_proj.iter().enumerate() {
            u[c * 4..c * 4 + 4].copy_from_slice(col);
        }
        u[16..20].copy_from_slice(&[0.4, -0.6, 0.8, 0.0]);
        queue.write_buffer(&r.uniforms, 0, bytemuck::cast_slice(&u));
        if r.generation != self.generation {
            if self.boxes.len() > r.capacity {
                r.capacity = self.boxes.len().next_power_of_two();
                r.instances = Renderer::instance_buffer(device, r.capacity);
            }
            if !self.boxes.is_empty() {
                queue.write_buffer(&r.instances, 0, bytemuck::cast_slice(self.boxes.as_slice()));
            }
            r.generation = self.generation;
            r.solid = self.solid as u32;
            r.total = self.boxes.len() as u32;
        }
        let overlay = &self.overlay[..self.overlay.len().min(MAX_OVERLAY)];
        if !overlay.is_empty() {
            queue.write_buffer(&r.overlay, 0, bytemuck::cast_slice(overlay));
        }
        r.overlay_count = overlay.len() as u32;
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        resources: &egui_wgpu::CallbackResources,
    ) {
        let Some(r) = resources.get::<Renderer>() else {
            return;
        };
        pass.set_bind_group(0, &r.bind_group, &[]);
        pass.set_vertex_buffer(0, r.vertices.slice(..));
        if r.total > 0 {
            pass.set_vertex_buffer(1, r.instances.slice(..));
            pass.set_pipeline(&r.opaque);
            pass.draw(0..36, 0..r.solid);
            if r.total > r.solid {
                pass.set_pipeline(&r.ghost);
                pass.draw(0..36, r.solid..r.total);
            }
        }
        if r.overlay_count > 0 {
            pass.set_vertex_buffer(1, r.overlay.slice(..));
            pass.set_pipeline(&r.ghost);
            pass.draw(0..36, 0..r.overlay_count);
        }
    }
}
