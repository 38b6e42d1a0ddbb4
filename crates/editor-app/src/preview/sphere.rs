//! The wgpu lit-sphere renderer: pipeline, per-slot table buffers, the environment texture, the
//! `#[repr(C)]` mirrors of the WGSL structs in `sphere.wgsl`, the egui paint callback, and an
//! offscreen path used by tests and by "export render".
//!
//! GPU resources follow egui's `custom3d_wgpu` pattern: one [`SphereRenderer`] lives in the egui
//! renderer's `callback_resources`; the per-frame [`SphereCallback`] carries plain data only (which
//! slot to draw and its [`SphereUniforms`]).
//!
//! Camera and light conventions are documented at the top of `sphere.wgsl`.

use crate::backend::{BasisEvaluation, BasisKind, GpuBasis};
use brdf_core::{BrdfTable, Grid};
use bytemuck::{Pod, Zeroable};
use std::collections::HashMap;
use wgpu::util::DeviceExt;

/// The WGSL source of the preview shader.
pub const SPHERE_WGSL: &str = include_str!("sphere.wgsl");

/// Lights the shader can take (key + fill + environment lights). Mirrors `MAX_LIGHTS` in WGSL.
pub const MAX_LIGHTS: usize = 32;

/// Format of offscreen renders (linear HDR radiance, read back for tests and EXR export).
pub const OFFSCREEN_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;

/// Offscreen format on backends where 32-bit float targets are not renderable (wgpu's GL).
pub const OFFSCREEN_FORMAT_HALF: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

/// The offscreen format `device` can render to.
pub fn offscreen_format(device: &wgpu::Device) -> wgpu::TextureFormat {
    if device.adapter_info().backend == wgpu::Backend::Gl {
        OFFSCREEN_FORMAT_HALF
    } else {
        OFFSCREEN_FORMAT
    }
}

/// IEEE half → f32.
pub fn f16_to_f32(h: u16) -> f32 {
    let sign = if h & 0x8000 != 0 { -1.0f32 } else { 1.0 };
    let exp = (h >> 10) & 0x1f;
    let frac = f32::from(h & 0x3ff);
    match exp {
        0 => sign * frac * 2f32.powi(-24),
        31 => {
            if frac == 0.0 {
                sign * f32::INFINITY
            } else {
                f32::NAN
            }
        }
        e => sign * (1.0 + frac / 1024.0) * 2f32.powi(i32::from(e) - 15),
    }
}

/// Mirror of WGSL `Light`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuLight {
    /// xyz: unit direction towards the light, view space; w unused.
    pub dir: [f32; 4],
    /// rgb: irradiance delivered to a surface facing the light (linear); w unused.
    pub rgb: [f32; 4],
}

/// Mirror of WGSL `Uniforms` (checked against naga's layout in the tests).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct SphereUniforms {
    /// θh, θd, φd resolutions and the cell count of the bound table.
    pub grid: [u32; 4],
    /// x: light count, y: encode sRGB in shader, z: environment background, w: table bound.
    pub flags: [u32; 4],
    /// x: exposure multiplier, y: sphere radius (NDC), z: environment intensity, w: unused.
    pub params: [f32; 4],
    /// Linear background colour (when the environment background is off).
    pub background: [f32; 4],
    /// x: 1 = evaluate the BRDF from the basis and residual bound at 3–5 (the bound table then
    /// only says which cells are valid), 0 = read the table; y: the basis' stored rows.
    pub recon: [u32; 4],
    /// x: residual weight, y: energy scale, z: ε of the log mapping; w unused.
    pub recon_params: [f32; 4],
    /// The evaluation's coefficients `a[k]` (rgb; w unused).
    pub coef: [[f32; 4]; 5],
    /// The lights; only the first `flags[0]` are read.
    pub lights: [GpuLight; MAX_LIGHTS],
}

impl Default for SphereUniforms {
    fn default() -> Self {
        SphereUniforms::zeroed()
    }
}

impl SphereUniforms {
    /// Evaluate from a basis (`Some`, with that basis' stored row count and ε) or from the table.
    pub fn with_evaluation(mut self, eval: Option<(&BasisEvaluation, usize, f32)>) -> Self {
        match eval {
            Some((e, rows, eps)) => {
                self.recon = [1, rows as u32, basis_index(e.basis), 0];
                self.recon_params = [e.residual_weight, e.scale, eps, 0.0];
                for (dst, a) in self.coef.iter_mut().zip(e.coefficients) {
                    *dst = [a[0], a[1], a[2], 0.0];
                }
            }
            None => {
                self.recon = [0; 4];
                self.recon_params = [0.0; 4];
                self.coef = [[0.0; 4]; 5];
            }
        }
        self
    }
}

fn basis_index(b: BasisKind) -> u32 {
    match b {
        BasisKind::Full => 0,
        BasisKind::Soft => 1,
    }
}

/// A directional light in view space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DirectionalLight {
    /// Unit direction from the surface towards the light (x right, y up, +z towards the viewer).
    pub dir_view: [f32; 3],
    /// Irradiance at normal incidence, linear RGB.
    pub irradiance_rgb: [f32; 3],
}

/// Everything the shader needs besides the table: built by the app from its UI state each frame.
#[derive(Clone, Debug, PartialEq)]
pub struct ShadeParams {
    /// Lights (truncated to [`MAX_LIGHTS`]).
    pub lights: Vec<DirectionalLight>,
    /// Linear exposure multiplier (2^EV).
    pub exposure: f32,
    /// Draw the environment behind the sphere.
    pub env_background: bool,
    /// Multiplier of the environment's radiance in the background.
    pub env_intensity: f32,
    /// Flat background colour, linear.
    pub background_rgb: [f32; 3],
    /// Sphere radius in NDC units (1 = touches the viewport edges).
    pub radius: f32,
}

impl Default for ShadeParams {
    fn default() -> Self {
        ShadeParams {
            lights: vec![DirectionalLight {
                dir_view: [0.0, 0.0, 1.0],
                irradiance_rgb: [1.0; 3],
            }],
            exposure: 1.0,
            env_background: false,
            env_intensity: 1.0,
            background_rgb: [0.02; 3],
            radius: 1.0,
        }
    }
}

impl ShadeParams {
    /// The uniform block for a table on `grid` (or none) and a target that does (`encode_srgb`
    /// true: non-sRGB window or kittest target) or does not need the shader to encode gamma.
    pub fn uniforms(&self, grid: Option<Grid>, encode_srgb: bool) -> SphereUniforms {
        let mut u = SphereUniforms::zeroed();
        if let Some(g) = grid {
            u.grid = [
                g.theta_h_res as u32,
                g.theta_d_res as u32,
                g.phi_d_res as u32,
                g.cell_count() as u32,
            ];
        }
        let n = self.lights.len().min(MAX_LIGHTS);
        for (dst, l) in u.lights.iter_mut().zip(self.lights.iter().take(n)) {
            let d = glam::Vec3::from(l.dir_view).normalize_or(glam::Vec3::Z);
            dst.dir = [d.x, d.y, d.z, 0.0];
            dst.rgb = [
                l.irradiance_rgb[0],
                l.irradiance_rgb[1],
                l.irradiance_rgb[2],
                0.0,
            ];
        }
        u.flags = [
            n as u32,
            u32::from(encode_srgb),
            u32::from(self.env_background),
            u32::from(grid.is_some()),
        ];
        u.params = [
            self.exposure,
            self.radius.max(1e-3),
            self.env_intensity,
            0.0,
        ];
        u.background = [
            self.background_rgb[0],
            self.background_rgb[1],
            self.background_rgb[2],
            1.0,
        ];
        u
    }
}

/// Which of the two tables a draw uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Slot {
    /// The material as loaded.
    Original = 0,
    /// The material after the current edit.
    Edited = 1,
}

impl Slot {
    /// Both slots.
    pub const ALL: [Slot; 2] = [Slot::Original, Slot::Edited];
}

struct SlotResources {
    uniform_buf: wgpu::Buffer,
    table_buf: wgpu::Buffer,
    table_len: usize,
    grid: Option<Grid>,
    /// Table mode (placeholder buffers at 3–5).
    bind_group: wgpu::BindGroup,
    /// Basis mode, per basis (full, soft): built when that basis and its residual are uploaded.
    basis_groups: [Option<wgpu::BindGroup>; 2],
    /// Bumped on every upload (lets callers skip redundant uploads).
    generation: u64,
}

/// Why a table could not be put on the GPU.
#[derive(Debug, thiserror::Error)]
pub enum UploadError {
    /// A basis or residual is larger than the device lets a storage buffer binding be.
    #[error(
        "basis data of {bytes} bytes exceeds this GPU's storage-buffer limit of {limit} bytes; \
         edits are previewed from tables instead"
    )]
    BasisTooLarge {
        /// Bytes needed.
        bytes: u64,
        /// Device limit.
        limit: u64,
    },
    /// The table is larger than the device lets a storage buffer binding be.
    #[error(
        "table of {bytes} bytes exceeds this GPU's storage-buffer limit of {limit} bytes; \
         preview unavailable for grid {grid}"
    )]
    TooLarge {
        /// Bytes needed.
        bytes: u64,
        /// Device limit.
        limit: u64,
        /// The grid.
        grid: Grid,
    },
}

/// GPU resources of the preview: stored in `egui_wgpu::Renderer::callback_resources`.
pub struct SphereRenderer {
    module: wgpu::ShaderModule,
    layout: wgpu::PipelineLayout,
    bind_group_layout: wgpu::BindGroupLayout,
    pipelines: HashMap<wgpu::TextureFormat, wgpu::RenderPipeline>,
    target_format: wgpu::TextureFormat,
    env_view: wgpu::TextureView,
    env_size: (u32, u32),
    slots: [SlotResources; 2],
    /// A 16-byte storage buffer bound where a mode does not read (WGSL needs every binding).
    placeholder: wgpu::Buffer,
    /// Per basis (full, soft): the uploaded [`GpuBasis`] (rows, row map) and its identity.
    bases: [Option<BasisBuffers>; 2],
    /// Per basis: the uploaded residual and the key it was uploaded under.
    residuals: [Option<(u64, wgpu::Buffer)>; 2],
}

struct BasisBuffers {
    key: usize,
    rows: wgpu::Buffer,
    row_of_flat: wgpu::Buffer,
}

/// Whether a target format needs the shader to encode sRGB itself (true for non-sRGB 8-bit
/// targets like egui's window surface and kittest's `Rgba8Unorm`; false for sRGB and float targets).
pub fn needs_shader_srgb(format: wgpu::TextureFormat) -> bool {
    !format.is_srgb()
        && !matches!(
            format,
            wgpu::TextureFormat::Rgba32Float | wgpu::TextureFormat::Rgba16Float
        )
}

impl SphereRenderer {
    /// Create the pipeline for `target_format` (the render state's), empty slots and a 1×1 black
    /// environment.
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        target_format: wgpu::TextureFormat,
    ) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("softpca sphere preview"),
            source: wgpu::ShaderSource::Wgsl(SPHERE_WGSL.into()),
        });
        let bind_group_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sphere bind group layout"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: wgpu::BufferSize::new(
                            std::mem::size_of::<SphereUniforms>() as u64,
                        ),
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Storage { read_only: true },
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: false },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                storage_entry(3),
                storage_entry(4),
                storage_entry(5),
            ],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("sphere pipeline layout"),
            bind_group_layouts: &[Some(&bind_group_layout)],
            immediate_size: 0,
        });
        let env_view = create_env_texture(device, queue, 1, 1, &[0.0; 4]);
        let placeholder = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("sphere placeholder"),
            contents: bytemuck::cast_slice(&[0u32; 4]),
            usage: wgpu::BufferUsages::STORAGE,
        });
        let slots = [
            empty_slot(device, &bind_group_layout, &env_view, &placeholder),
            empty_slot(device, &bind_group_layout, &env_view, &placeholder),
        ];
        let mut r = SphereRenderer {
            module,
            layout,
            bind_group_layout,
            pipelines: HashMap::new(),
            target_format,
            env_view,
            env_size: (1, 1),
            slots,
            placeholder,
            bases: [None, None],
            residuals: [None, None],
        };
        r.ensure_pipeline(device, target_format);
        r
    }

    /// The format the on-screen pipeline renders to.
    pub fn target_format(&self) -> wgpu::TextureFormat {
        self.target_format
    }

    fn ensure_pipeline(&mut self, device: &wgpu::Device, format: wgpu::TextureFormat) {
        if self.pipelines.contains_key(&format) {
            return;
        }
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("sphere pipeline"),
            layout: Some(&self.layout),
            vertex: wgpu::VertexState {
                module: &self.module,
                entry_point: Some("vs_main"),
                buffers: &[],
                compilation_options: wgpu::PipelineCompilationOptions::default(),
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: None,
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &self.module,
                entry_point: Some("fs_main"),
                targets: &[Some(wgpu::ColorTargetState {
                    format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
                compilation_options: wgpu::PipelineCompilationOptions::default(),
            }),
            multiview_mask: None,
            cache: None,
        });
        self.pipelines.insert(format, pipeline);
    }

    /// Grid of the table in `slot`, if one is uploaded.
    pub fn slot_grid(&self, slot: Slot) -> Option<Grid> {
        self.slots[slot as usize].grid
    }

    /// Upload counter of `slot`.
    pub fn slot_generation(&self, slot: Slot) -> u64 {
        self.slots[slot as usize].generation
    }

    /// Put `table` into `slot` (reallocating when the size changes). `None` clears the slot.
    pub fn upload_table(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        slot: Slot,
        table: Option<&BrdfTable>,
    ) -> Result<(), UploadError> {
        let Some(table) = table else {
            let s = &mut self.slots[slot as usize];
            s.grid = None;
            s.generation += 1;
            return Ok(());
        };
        let values = table.values();
        let bytes = std::mem::size_of_val(values) as u64;
        let limit = Self::storage_limit(device);
        if bytes > limit {
            return Err(UploadError::TooLarge {
                bytes,
                limit,
                grid: table.grid(),
            });
        }
        let s = &mut self.slots[slot as usize];
        if s.table_len != values.len() {
            s.table_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("sphere brdf table"),
                contents: bytemuck::cast_slice(values),
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            });
            s.table_len = values.len();
            s.grid = Some(table.grid());
            s.generation += 1;
            self.rebuild_groups(device, slot);
        } else {
            queue.write_buffer(&s.table_buf, 0, bytemuck::cast_slice(values));
            s.grid = Some(table.grid());
            s.generation += 1;
        }
        Ok(())
    }

    /// Replace the environment texture with linear RGBA texels (`width × height`, row 0 = +y).
    pub fn set_environment(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        width: u32,
        height: u32,
        rgba: &[f32],
    ) {
        self.env_view = create_env_texture(device, queue, width, height, rgba);
        self.env_size = (width, height);
        for slot in Slot::ALL {
            self.rebuild_groups(device, slot);
        }
    }

    /// Rebuild `slot`'s bind groups (after a buffer behind them changed).
    fn rebuild_groups(&mut self, device: &wgpu::Device, slot: Slot) {
        let s = &self.slots[slot as usize];
        let ph = &self.placeholder;
        let table_mode = make_bind_group(
            device,
            &self.bind_group_layout,
            &s.uniform_buf,
            &s.table_buf,
            &self.env_view,
            [ph, ph, ph],
        );
        let basis_groups = std::array::from_fn(|b| {
            let (Some(basis), Some((_, res))) = (&self.bases[b], &self.residuals[b]) else {
                return None;
            };
            Some(make_bind_group(
                device,
                &self.bind_group_layout,
                &s.uniform_buf,
                &s.table_buf,
                &self.env_view,
                [&basis.rows, &basis.row_of_flat, res],
            ))
        });
        let s = &mut self.slots[slot as usize];
        s.bind_group = table_mode;
        s.basis_groups = basis_groups;
    }

    fn storage_limit(device: &wgpu::Device) -> u64 {
        device
            .limits()
            .max_storage_buffer_binding_size
            .min(device.limits().max_buffer_size)
    }

    /// Upload a basis for evaluating edits on the GPU (once per basis: `key` identifies the data,
    /// e.g. its address; the same key again is free).
    pub fn set_basis(
        &mut self,
        device: &wgpu::Device,
        key: usize,
        basis: &GpuBasis,
    ) -> Result<(), UploadError> {
        let b = basis_index(basis.kind) as usize;
        if self.bases[b].as_ref().is_some_and(|x| x.key == key) {
            return Ok(());
        }
        let bytes = std::mem::size_of_val(basis.rows.as_slice()) as u64;
        let limit = Self::storage_limit(device);
        if bytes > limit {
            return Err(UploadError::BasisTooLarge { bytes, limit });
        }
        let rows = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("sphere basis rows"),
            contents: bytemuck::cast_slice(&basis.rows),
            usage: wgpu::BufferUsages::STORAGE,
        });
        let row_of_flat = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("sphere basis row map"),
            contents: bytemuck::cast_slice(&basis.row_of_flat),
            usage: wgpu::BufferUsages::STORAGE,
        });
        self.bases[b] = Some(BasisBuffers {
            key,
            rows,
            row_of_flat,
        });
        self.rebuild_groups(device, Slot::Edited);
        Ok(())
    }

    /// Upload the loaded material's residual in `basis` (`key` as in [`SphereRenderer::set_basis`]).
    pub fn set_residual(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        basis: BasisKind,
        key: u64,
        residual: &[f32],
    ) -> Result<(), UploadError> {
        let b = basis_index(basis) as usize;
        if self.residuals[b].as_ref().is_some_and(|(k, _)| *k == key) {
            return Ok(());
        }
        let bytes = std::mem::size_of_val(residual) as u64;
        let limit = Self::storage_limit(device);
        if bytes > limit {
            return Err(UploadError::BasisTooLarge { bytes, limit });
        }
        match &self.residuals[b] {
            Some((_, buf)) if buf.size() == bytes.max(16) => {
                queue.write_buffer(buf, 0, bytemuck::cast_slice(residual));
                self.residuals[b] = self.residuals[b].take().map(|(_, buf)| (key, buf));
            }
            _ => {
                let buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("sphere residual"),
                    contents: bytemuck::cast_slice(if residual.is_empty() {
                        &[0.0f32; 4][..]
                    } else {
                        residual
                    }),
                    usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                });
                self.residuals[b] = Some((key, buf));
                self.rebuild_groups(device, Slot::Edited);
            }
        }
        Ok(())
    }

    /// Whether `basis` and a residual for it are on the GPU (basis-mode draws of that basis work).
    pub fn basis_ready(&self, basis: BasisKind) -> bool {
        self.slots[Slot::Edited as usize].basis_groups[basis_index(basis) as usize].is_some()
    }

    /// Size of the bound environment texture.
    pub fn environment_size(&self) -> (u32, u32) {
        self.env_size
    }

    /// Write the uniforms of `slot` (call before drawing it). The `grid` and `flags.w` fields are
    /// overwritten from what the slot actually holds.
    pub fn write_uniforms(&self, queue: &wgpu::Queue, slot: Slot, uniforms: &SphereUniforms) {
        let s = &self.slots[slot as usize];
        let mut u = *uniforms;
        match s.grid {
            Some(g) => {
                u.grid = [
                    g.theta_h_res as u32,
                    g.theta_d_res as u32,
                    g.phi_d_res as u32,
                    g.cell_count() as u32,
                ];
                u.flags[3] = 1;
            }
            None => u.flags[3] = 0,
        }
        queue.write_buffer(&s.uniform_buf, 0, bytemuck::bytes_of(&u));
    }

    /// Record the draw of `slot` with the pipeline of `format` (which must have been created:
    /// the target format always is; offscreen formats by [`SphereRenderer::render_offscreen`]).
    /// `uniforms` (the ones written for this draw) choose table or basis mode.
    pub fn draw(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        slot: Slot,
        format: wgpu::TextureFormat,
        uniforms: &SphereUniforms,
    ) {
        let Some(pipeline) = self.pipelines.get(&format) else {
            return;
        };
        let s = &self.slots[slot as usize];
        let group = if uniforms.recon[0] == 1 {
            match s.basis_groups.get(uniforms.recon[2] as usize) {
                Some(Some(g)) => g,
                // Not uploaded: draw nothing rather than a wrong table.
                _ => return,
            }
        } else {
            &s.bind_group
        };
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, group, &[]);
        pass.draw(0..3, 0..1);
    }

    /// Render `slot` offscreen at `size × size` pixels into linear float radiance
    /// (no gamma, exposure applied) and read it back: row-major RGBA, row 0 at the top.
    pub fn render_offscreen(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        slot: Slot,
        params: &ShadeParams,
        size: u32,
        eval: Option<(&BasisEvaluation, usize, f32)>,
    ) -> anyhow::Result<Vec<[f32; 4]>> {
        use anyhow::Context as _;
        let size = size.clamp(1, 4096);
        let format = offscreen_format(device);
        let half = format == OFFSCREEN_FORMAT_HALF;
        self.ensure_pipeline(device, format);
        let uniforms = params
            .uniforms(self.slot_grid(slot), false)
            .with_evaluation(eval);
        self.write_uniforms(queue, slot, &uniforms);
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("sphere offscreen"),
            size: wgpu::Extent3d {
                width: size,
                height: size,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        let bytes_per_pixel = if half { 8u32 } else { 16 };
        let unpadded = size * bytes_per_pixel;
        let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let padded = unpadded.div_ceil(align) * align;
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("sphere readback"),
            size: u64::from(padded) * u64::from(size),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("sphere offscreen"),
        });
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("sphere offscreen pass"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            self.draw(&mut pass, slot, format, &uniforms);
        }
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded),
                    rows_per_image: Some(size),
                },
            },
            wgpu::Extent3d {
                width: size,
                height: size,
                depth_or_array_layers: 1,
            },
        );
        queue.submit(Some(encoder.finish()));
        let slice = readback.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .context("waiting for the GPU")?;
        rx.recv()
            .context("readback callback dropped")?
            .context("mapping the readback buffer")?;
        let mut out = Vec::with_capacity((size * size) as usize);
        {
            let data = slice
                .get_mapped_range()
                .context("reading the mapped readback buffer")?;
            for row in 0..size as usize {
                let start = row * padded as usize;
                let row_bytes = &data[start..start + unpadded as usize];
                if half {
                    let v: Vec<f32> = row_bytes
                        .chunks_exact(2)
                        .map(|b| f16_to_f32(u16::from_le_bytes([b[0], b[1]])))
                        .collect();
                    out.extend(v.chunks_exact(4).map(|c| [c[0], c[1], c[2], c[3]]));
                } else {
                    let floats: &[f32] = bytemuck::cast_slice(row_bytes);
                    out.extend(floats.chunks_exact(4).map(|c| [c[0], c[1], c[2], c[3]]));
                }
            }
        }
        readback.unmap();
        Ok(out)
    }
}

fn storage_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only: true },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

fn empty_slot(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    env_view: &wgpu::TextureView,
    placeholder: &wgpu::Buffer,
) -> SlotResources {
    let uniform_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("sphere uniforms"),
        contents: bytemuck::bytes_of(&SphereUniforms::zeroed()),
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
    });
    // One invalid cell per channel: a valid binding until a real table arrives.
    let table_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("sphere brdf table (empty)"),
        contents: bytemuck::cast_slice(&[-1.0f32; 4]),
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
    });
    let ph = placeholder;
    let bind_group = make_bind_group(
        device,
        layout,
        &uniform_buf,
        &table_buf,
        env_view,
        [ph, ph, ph],
    );
    SlotResources {
        uniform_buf,
        table_buf,
        table_len: 4,
        grid: None,
        bind_group,
        basis_groups: [None, None],
        generation: 0,
    }
}

fn make_bind_group(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    uniform_buf: &wgpu::Buffer,
    table_buf: &wgpu::Buffer,
    env_view: &wgpu::TextureView,
    basis: [&wgpu::Buffer; 3],
) -> wgpu::BindGroup {
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("sphere bind group"),
        layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: uniform_buf.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: table_buf.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: wgpu::BindingResource::TextureView(env_view),
            },
            wgpu::BindGroupEntry {
                binding: 3,
                resource: basis[0].as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 4,
                resource: basis[1].as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 5,
                resource: basis[2].as_entire_binding(),
            },
        ],
    })
}

fn create_env_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    width: u32,
    height: u32,
    rgba: &[f32],
) -> wgpu::TextureView {
    let (width, height, data): (u32, u32, &[f32]) =
        if width == 0 || height == 0 || rgba.len() != (width * height * 4) as usize {
            (1, 1, &[0.0; 4])
        } else {
            (width, height, rgba)
        };
    let texture = device.create_texture_with_data(
        queue,
        &wgpu::TextureDescriptor {
            label: Some("sphere environment"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba32Float,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        },
        wgpu::util::TextureDataOrder::LayerMajor,
        bytemuck::cast_slice(data),
    );
    texture.create_view(&wgpu::TextureViewDescriptor::default())
}

/// The per-frame paint callback: plain data only; the resources are looked up in
/// `callback_resources`.
#[derive(Clone, Copy, Debug)]
pub struct SphereCallback {
    /// Which table to draw.
    pub slot: Slot,
    /// Uniforms for this draw.
    pub uniforms: SphereUniforms,
}

impl egui_wgpu::CallbackTrait for SphereCallback {
    fn prepare(
        &self,
        _device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen_descriptor: &egui_wgpu::ScreenDescriptor,
        _egui_encoder: &mut wgpu::CommandEncoder,
        callback_resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        if let Some(r) = callback_resources.get::<SphereRenderer>() {
            r.write_uniforms(queue, self.slot, &self.uniforms);
        }
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        render_pass: &mut wgpu::RenderPass<'static>,
        callback_resources: &egui_wgpu::CallbackResources,
    ) {
        if let Some(r) = callback_resources.get::<SphereRenderer>() {
            r.draw(render_pass, self.slot, r.target_format(), &self.uniforms);
        }
    }
}

/// Device limits the preview asks for: the adapter's own (storage buffers big enough for a full
/// MERL table, 17.5 MB, which egui's WebGL2-level defaults for the GL backend would not allow),
/// with the 2-D texture size egui needs.
pub fn preview_limits(adapter: &wgpu::Adapter) -> wgpu::Limits {
    let mut limits = adapter.limits();
    limits.max_texture_dimension_2d = limits.max_texture_dimension_2d.max(2048);
    limits
}

/// A device descriptor for egui-wgpu's `WgpuSetupCreateNew::device_descriptor`.
pub fn device_descriptor(adapter: &wgpu::Adapter) -> wgpu::DeviceDescriptor<'static> {
    wgpu::DeviceDescriptor {
        label: Some("softpca editor device"),
        required_limits: preview_limits(adapter),
        ..Default::default()
    }
}

/// A headless device for tests and tools, or the reason none exists (no adapter). Honours
/// `WGPU_BACKEND`.
pub fn headless_device() -> Result<(wgpu::Adapter, wgpu::Device, wgpu::Queue), String> {
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
        power_preference: wgpu::PowerPreference::LowPower,
        ..Default::default()
    }))
    .map_err(|e| format!("no wgpu adapter: {e}"))?;
    let (device, queue) = pollster::block_on(adapter.request_device(&device_descriptor(&adapter)))
        .map_err(|e| format!("no wgpu device: {e}"))?;
    Ok((adapter, device, queue))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_floats_decode() {
        assert_eq!(f16_to_f32(0x3c00), 1.0);
        assert_eq!(f16_to_f32(0xc000), -2.0);
        assert_eq!(f16_to_f32(0x3555), 0.333_251_95);
        assert_eq!(f16_to_f32(0x0001), 2f32.powi(-24));
        assert!(f16_to_f32(0x7c00).is_infinite());
        assert!(f16_to_f32(0x7e00).is_nan());
    }
}
