//! The wgpu lit-sphere renderer: per-slot table buffers, the environment, the accumulation
//! images, the egui paint callback, and an offscreen path used by tests and by "export render".
//! The uniform mirrors of `sphere.wgsl` are in [`super::uniforms`] (re-exported here), the
//! layouts, pipelines and bind groups in `bindings`.
//!
//! GPU resources follow egui's `custom3d_wgpu` pattern: one [`SphereRenderer`] lives in the egui
//! renderer's `callback_resources`; the per-frame [`SphereCallback`] carries plain data only (which
//! slot to draw, its [`SphereUniforms`] and its size in pixels).
//!
//! Each slot keeps an accumulation image: `prepare` adds one batch of shading to it when what it
//! depends on changed (a new batch 0) or it is not converged yet (the environment's samples,
//! [`ENV_BATCHES`](super::uniforms::ENV_BATCHES) batches), and `paint` only displays it. A drag
//! re-renders one batch of the slot that changed; an idle preview refines itself and then costs
//! one texture read per pixel.
//!
//! Camera and light conventions are documented at the top of `sphere.wgsl`.

use super::bindings::{
    ADDITIVE, accumulation_layouts, create_env_texture, display_layouts, env_sampler,
    make_bind_group, make_pipeline,
};
use super::uniforms::f16_to_f32;
// The uniform mirrors and shading parameters, at the paths the tests and tools use.
use super::uniforms::{ShadeParams, SphereUniforms};
use crate::backend::{BasisEvaluation, GpuBasis};
use brdf_core::{merl::Grid, table::BrdfTable};
use bytemuck::Zeroable;
use softpca::BasisKind;
use softpca_basis::basis::PerBasis;
use std::collections::HashMap;
use wgpu::util::DeviceExt;

/// The WGSL source of the preview shader.
pub const SPHERE_WGSL: &str = include_str!("sphere.wgsl");

/// Format of the per-slot accumulation images (blendable in core WebGPU).
pub const ACCUM_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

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
    basis_groups: PerBasis<Option<wgpu::BindGroup>>,
    /// Bumped on every upload (lets callers skip redundant uploads, and resets accumulation).
    generation: u64,
    /// Uniforms of the display pass (the accumulation pass uses `uniform_buf`).
    display_buf: wgpu::Buffer,
    /// The accumulation image and its display bind group.
    accum: Option<Accum>,
    /// What the accumulated image shows ([`SphereUniforms::accumulation_key`] with content
    /// generations and size) and how many batches it holds of how many.
    key: u64,
    batches: u32,
    target: u32,
}

struct Accum {
    size: u32,
    view: wgpu::TextureView,
    /// The low-resolution estimate of the environment's light converged in one pass, and the
    /// directional lights' image (environment lighting; the batches hold the environment only).
    estimate_view: wgpu::TextureView,
    lights_view: wgpu::TextureView,
    display_group: wgpu::BindGroup,
}

/// Side of a slot's low-resolution estimate for an image `size` pixels wide: about 1/6 of it,
/// so the estimate's every-batch pass costs about one full-resolution batch.
pub fn estimate_size(size: u32) -> u32 {
    size.div_ceil(6).clamp(8, size.max(8))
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
    bind_group_layout: wgpu::BindGroupLayout,
    display_layout: wgpu::PipelineLayout,
    display_bind_group_layout: wgpu::BindGroupLayout,
    accum_pipeline: wgpu::RenderPipeline,
    /// Display pipelines per target format.
    pipelines: HashMap<wgpu::TextureFormat, wgpu::RenderPipeline>,
    target_format: wgpu::TextureFormat,
    env_view: wgpu::TextureView,
    env_sampler: wgpu::Sampler,
    env_size: (u32, u32),
    env_levels: u32,
    env_generation: u64,
    /// Woken when an image needs more batches (set by the app; tests leave it unset).
    repaint: Option<egui::Context>,
    slots: [SlotResources; 2],
    /// A 16-byte storage buffer bound where a mode does not read (WGSL needs every binding).
    placeholder: wgpu::Buffer,
    /// Per basis (full, soft): the uploaded [`GpuBasis`] (rows, row map) and its identity.
    bases: PerBasis<Option<BasisBuffers>>,
    /// Per basis: the uploaded residual and the key it was uploaded under.
    residuals: PerBasis<Option<(u64, wgpu::Buffer)>>,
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
        let (bind_group_layout, layout) = accumulation_layouts(device);
        let (display_bind_group_layout, display_layout) = display_layouts(device);
        let accum_pipeline = make_pipeline(
            device,
            &module,
            &layout,
            "fs_accum",
            ACCUM_FORMAT,
            Some(ADDITIVE),
        );
        let (env_view, env_levels) = create_env_texture(device, queue, 1, 1, &[0.0; 4]);
        let env_sampler = env_sampler(device);
        let placeholder = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("sphere placeholder"),
            contents: bytemuck::cast_slice(&[0u32; 4]),
            usage: wgpu::BufferUsages::STORAGE,
        });
        let slots = [
            empty_slot(
                device,
                &bind_group_layout,
                &env_view,
                &env_sampler,
                &placeholder,
            ),
            empty_slot(
                device,
                &bind_group_layout,
                &env_view,
                &env_sampler,
                &placeholder,
            ),
        ];
        let mut r = SphereRenderer {
            module,
            bind_group_layout,
            display_layout,
            display_bind_group_layout,
            accum_pipeline,
            pipelines: HashMap::new(),
            target_format,
            env_view,
            env_sampler,
            env_size: (1, 1),
            env_levels,
            env_generation: 0,
            repaint: None,
            slots,
            placeholder,
            bases: PerBasis::default(),
            residuals: PerBasis::default(),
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
        let pipeline = make_pipeline(
            device,
            &self.module,
            &self.display_layout,
            "fs_display",
            format,
            None,
        );
        self.pipelines.insert(format, pipeline);
    }

    /// Wake `ctx` when a preview image needs more batches (the app sets its context).
    pub fn set_repaint_context(&mut self, ctx: Option<egui::Context>) {
        self.repaint = ctx;
    }

    /// Whether a slot's image is still being refined (fewer batches than it converges with).
    pub fn refining(&self) -> bool {
        self.slots
            .iter()
            .any(|s| s.accum.is_some() && s.batches > 0 && s.batches < s.target)
    }

    /// Batches accumulated in `slot`'s image and the batches it converges with (tests).
    pub fn accumulation(&self, slot: Slot) -> (u32, u32) {
        let s = &self.slots[slot as usize];
        (s.batches, s.target)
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
        let (view, levels) = create_env_texture(device, queue, width, height, rgba);
        self.env_view = view;
        self.env_levels = levels;
        self.env_size = (width, height);
        self.env_generation += 1;
        for s in &mut self.slots {
            s.accum = None;
        }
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
            &self.env_sampler,
            [ph, ph, ph],
        );
        let basis_groups = PerBasis::from_fn(|b| {
            let (Some(basis), Some((_, res))) = (&self.bases[b], &self.residuals[b]) else {
                return None;
            };
            Some(make_bind_group(
                device,
                &self.bind_group_layout,
                &s.uniform_buf,
                &s.table_buf,
                &self.env_view,
                &self.env_sampler,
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
        let b = basis.kind;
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
        self.slots[Slot::Edited as usize].generation += 1;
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
        let b = basis;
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
                self.slots[Slot::Edited as usize].generation += 1;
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
                self.slots[Slot::Edited as usize].generation += 1;
                self.rebuild_groups(device, Slot::Edited);
            }
        }
        Ok(())
    }

    /// Whether `basis` and a residual for it are on the GPU (basis-mode draws of that basis work).
    pub fn basis_ready(&self, basis: BasisKind) -> bool {
        self.slots[Slot::Edited as usize].basis_groups[basis].is_some()
    }

    /// Size of the bound environment texture.
    pub fn environment_size(&self) -> (u32, u32) {
        self.env_size
    }

    /// The uniforms as the shader gets them: the slot's grid and table flag, the environment's
    /// mip count.
    fn resolved(&self, slot: Slot, uniforms: &SphereUniforms) -> SphereUniforms {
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
        u.sampling[3] = self.env_levels;
        u
    }

    /// Write `slot`'s accumulation uniforms (batch 0).
    pub fn write_uniforms(&self, queue: &wgpu::Queue, slot: Slot, uniforms: &SphereUniforms) {
        let u = self.resolved(slot, uniforms);
        queue.write_buffer(
            &self.slots[slot as usize].uniform_buf,
            0,
            bytemuck::bytes_of(&u),
        );
    }

    /// The bind group of the accumulation pass for `uniforms` (table or basis mode).
    fn accum_group(&self, slot: Slot, uniforms: &SphereUniforms) -> Option<&wgpu::BindGroup> {
        let s = &self.slots[slot as usize];
        if uniforms.recon[0] == 1 {
            // `recon.z` is the basis' position in `BasisKind::BOTH` (see `SphereUniforms::recon`).
            BasisKind::BOTH
                .get(uniforms.recon[2] as usize)
                .and_then(|&b| s.basis_groups[b].as_ref())
        } else {
            Some(&s.bind_group)
        }
    }

    /// Bring `slot`'s accumulation image of `size` pixels one batch further when `uniforms`
    /// (or the slot's content) changed or it has not converged: writes the uniforms and records
    /// the pass in `encoder`. Then writes the display uniforms. Returns whether the image is
    /// converged.
    pub fn prepare_slot(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        slot: Slot,
        uniforms: &SphereUniforms,
        size: u32,
    ) -> bool {
        use std::hash::{Hash, Hasher};
        let size = size.clamp(1, 4096);
        let k = slot as usize;
        let mut u = self.resolved(slot, uniforms);
        let key = {
            let mut h = std::collections::hash_map::DefaultHasher::new();
            (
                u.accumulation_key(),
                self.slots[k].generation,
                self.env_generation,
                size,
            )
                .hash(&mut h);
            h.finish()
        };
        if self.slots[k].accum.as_ref().is_none_or(|a| a.size != size) {
            let accum = self.create_accum(device, slot, size);
            self.slots[k].accum = Some(accum);
            self.slots[k].batches = 0;
        }
        if self.slots[k].key != key {
            self.slots[k].key = key;
            self.slots[k].batches = 0;
        }
        let target = u.batches();
        self.slots[k].target = target;
        let s = &self.slots[k];
        if s.batches < target
            && let (Some(group), Some(accum)) = (self.accum_group(slot, &u), &s.accum)
        {
            u.sampling[0] = s.batches;
            queue.write_buffer(&s.uniform_buf, 0, bytemuck::bytes_of(&u));
            let first = s.batches == 0;
            accumulation_pass(
                encoder,
                &self.accum_pipeline,
                group,
                &accum.view,
                first,
                0..3,
            );
            if first && target > 1 {
                // The converged low-resolution estimate shown until the batches catch up, and
                // the lights, exact in one pass.
                let view = &accum.estimate_view;
                accumulation_pass(encoder, &self.accum_pipeline, group, view, true, 3..6);
                let view = &accum.lights_view;
                accumulation_pass(encoder, &self.accum_pipeline, group, view, true, 6..9);
            }
            self.slots[k].batches += 1;
        }
        let s = &self.slots[k];
        let mut d = u;
        d.sampling_params[1] = s.batches as f32;
        queue.write_buffer(&s.display_buf, 0, bytemuck::bytes_of(&d));
        s.batches >= target
    }

    fn create_accum(&self, device: &wgpu::Device, slot: Slot, size: u32) -> Accum {
        let image = |label, side| {
            device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size: wgpu::Extent3d {
                        width: side,
                        height: side,
                        depth_or_array_layers: 1,
                    },
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format: ACCUM_FORMAT,
                    usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                        | wgpu::TextureUsages::TEXTURE_BINDING,
                    view_formats: &[],
                })
                .create_view(&wgpu::TextureViewDescriptor::default())
        };
        let view = image("sphere accumulation", size);
        let estimate_view = image("sphere estimate", estimate_size(size));
        let lights_view = image("sphere lights", size);
        let display_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sphere display bind group"),
            layout: &self.display_bind_group_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: self.slots[slot as usize].display_buf.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(&self.env_view),
                },
                wgpu::BindGroupEntry {
                    binding: 6,
                    resource: wgpu::BindingResource::Sampler(&self.env_sampler),
                },
                wgpu::BindGroupEntry {
                    binding: 7,
                    resource: wgpu::BindingResource::TextureView(&view),
                },
                wgpu::BindGroupEntry {
                    binding: 8,
                    resource: wgpu::BindingResource::TextureView(&estimate_view),
                },
                wgpu::BindGroupEntry {
                    binding: 9,
                    resource: wgpu::BindingResource::TextureView(&lights_view),
                },
            ],
        });
        Accum {
            size,
            view,
            estimate_view,
            lights_view,
            display_group,
        }
    }

    /// Display `slot`'s accumulated image (after [`SphereRenderer::prepare_slot`]) into a pass
    /// whose target has `format`.
    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>, slot: Slot, format: wgpu::TextureFormat) {
        let (Some(pipeline), Some(accum)) = (
            self.pipelines.get(&format),
            &self.slots[slot as usize].accum,
        ) else {
            return;
        };
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &accum.display_group, &[]);
        pass.draw(0..3, 0..1);
    }

    /// Render `slot` offscreen at `size` pixels, converged (every batch), and read it back as
    /// linear RGBA (tests, export). `eval`: evaluate the edited slot from the basis.
    pub fn render_offscreen(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        slot: Slot,
        params: &ShadeParams,
        size: u32,
        eval: Option<(&BasisEvaluation, usize, f32)>,
    ) -> anyhow::Result<Vec<[f32; 4]>> {
        self.render_offscreen_after(device, queue, slot, params, size, eval, u32::MAX)
    }

    /// As [`SphereRenderer::render_offscreen`], but displayed after at most `batches` batches,
    /// as the screen shows it on that frame (1: the first frame after a change).
    #[allow(clippy::too_many_arguments)]
    pub fn render_offscreen_after(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        slot: Slot,
        params: &ShadeParams,
        size: u32,
        eval: Option<(&BasisEvaluation, usize, f32)>,
        batches: u32,
    ) -> anyhow::Result<Vec<[f32; 4]>> {
        use anyhow::Context as _;
        let size = size.clamp(1, 4096);
        let format = offscreen_format(device);
        let half = format == OFFSCREEN_FORMAT_HALF;
        self.ensure_pipeline(device, format);
        let uniforms = params
            .uniforms(self.slot_grid(slot), false)
            .with_evaluation(eval);
        // The on-screen image of this slot is replaced; force a fresh accumulation.
        self.slots[slot as usize].key = 0;
        for _ in 0..batches.max(1) {
            let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("sphere offscreen accumulation"),
            });
            let done = self.prepare_slot(device, queue, &mut encoder, slot, &uniforms, size);
            queue.submit(Some(encoder.finish()));
            if done {
                break;
            }
        }
        // The next on-screen frame re-accumulates at its own size.
        self.slots[slot as usize].key = 0;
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
            self.draw(&mut pass, slot, format);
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

/// Record one accumulation draw of `vertices` (0..3: a batch; 3..6: the estimate; 6..9: the
/// lights) into `target`, cleared first when `clear`.
fn accumulation_pass(
    encoder: &mut wgpu::CommandEncoder,
    pipeline: &wgpu::RenderPipeline,
    group: &wgpu::BindGroup,
    target: &wgpu::TextureView,
    clear: bool,
    vertices: std::ops::Range<u32>,
) {
    let load = if clear {
        wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT)
    } else {
        wgpu::LoadOp::Load
    };
    let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some("sphere accumulation pass"),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: target,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load,
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: None,
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    });
    pass.set_pipeline(pipeline);
    pass.set_bind_group(0, group, &[]);
    pass.draw(vertices, 0..1);
}

fn empty_slot(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    env_view: &wgpu::TextureView,
    env_sampler: &wgpu::Sampler,
    placeholder: &wgpu::Buffer,
) -> SlotResources {
    let uniform_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("sphere uniforms"),
        contents: bytemuck::bytes_of(&SphereUniforms::zeroed()),
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
    });
    let display_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("sphere display uniforms"),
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
        env_sampler,
        [ph, ph, ph],
    );
    SlotResources {
        uniform_buf,
        table_buf,
        table_len: 4,
        grid: None,
        bind_group,
        basis_groups: PerBasis::default(),
        generation: 0,
        display_buf,
        accum: None,
        key: 0,
        batches: 0,
        target: 1,
    }
}

/// The per-frame paint callback: plain data only; the resources are looked up in
/// `callback_resources`.
#[derive(Clone, Copy, Debug)]
pub struct SphereCallback {
    /// Which table to draw.
    pub slot: Slot,
    /// Uniforms for this draw.
    pub uniforms: SphereUniforms,
    /// Side of the drawn square in physical pixels (the accumulation image's size).
    pub size_px: u32,
}

impl egui_wgpu::CallbackTrait for SphereCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen_descriptor: &egui_wgpu::ScreenDescriptor,
        egui_encoder: &mut wgpu::CommandEncoder,
        callback_resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        if let Some(r) = callback_resources.get_mut::<SphereRenderer>() {
            let done = r.prepare_slot(
                device,
                queue,
                egui_encoder,
                self.slot,
                &self.uniforms,
                self.size_px,
            );
            if !done && let Some(ctx) = &r.repaint {
                ctx.request_repaint();
            }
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
            r.draw(render_pass, self.slot, r.target_format());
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
