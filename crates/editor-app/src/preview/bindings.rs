//! The preview's bind group layout entries, render pipelines and bind groups, and the
//! environment texture with its mip chain: the wgpu plumbing [`super::sphere::SphereRenderer`]
//! builds its resources with. Binding numbers are those of `sphere.wgsl`.

use super::uniforms::{SphereUniforms, f32_to_f16};
use wgpu::util::DeviceExt;

/// The accumulation pass's bind group layout (0 uniforms, 1 table, 2 environment, 3–5 basis
/// rows, row map and residual, 6 sampler) and its pipeline layout.
pub(super) fn accumulation_layouts(
    device: &wgpu::Device,
) -> (wgpu::BindGroupLayout, wgpu::PipelineLayout) {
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
                        std::mem::size_of::<SphereUniforms>() as u64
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
            texture_entry(2, true),
            storage_entry(3),
            storage_entry(4),
            storage_entry(5),
            sampler_entry(6),
        ],
    });
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("sphere accumulation layout"),
        bind_group_layouts: &[Some(&bind_group_layout)],
        immediate_size: 0,
    });
    (bind_group_layout, layout)
}

/// The display pass's bind group layout (0 uniforms, 2 environment, 6 sampler, 7 the
/// accumulation image, 8 its low-resolution estimate, 9 the lights' image) and its pipeline
/// layout.
pub(super) fn display_layouts(
    device: &wgpu::Device,
) -> (wgpu::BindGroupLayout, wgpu::PipelineLayout) {
    let display_bind_group_layout =
        device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sphere display bind group layout"),
            entries: &[
                uniform_entry(0),
                texture_entry(2, true),
                sampler_entry(6),
                texture_entry(7, false),
                texture_entry(8, true),
                texture_entry(9, false),
            ],
        });
    let display_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("sphere display layout"),
        bind_group_layouts: &[Some(&display_bind_group_layout)],
        immediate_size: 0,
    });
    (display_bind_group_layout, display_layout)
}

/// The accumulation pass's blend: each batch adds to the image.
pub(super) const ADDITIVE: wgpu::BlendState = wgpu::BlendState {
    color: wgpu::BlendComponent {
        src_factor: wgpu::BlendFactor::One,
        dst_factor: wgpu::BlendFactor::One,
        operation: wgpu::BlendOperation::Add,
    },
    alpha: wgpu::BlendComponent::REPLACE,
};

/// The environment's sampler: wraps in longitude, clamps in latitude, trilinear.
pub(super) fn env_sampler(device: &wgpu::Device) -> wgpu::Sampler {
    device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("sphere environment sampler"),
        address_mode_u: wgpu::AddressMode::Repeat,
        address_mode_v: wgpu::AddressMode::ClampToEdge,
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        mipmap_filter: wgpu::MipmapFilterMode::Linear,
        ..Default::default()
    })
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

fn uniform_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: wgpu::BufferSize::new(std::mem::size_of::<SphereUniforms>() as u64),
        },
        count: None,
    }
}

fn texture_entry(binding: u32, filterable: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable },
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        },
        count: None,
    }
}

fn sampler_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
        count: None,
    }
}

pub(super) fn make_pipeline(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    layout: &wgpu::PipelineLayout,
    fragment: &str,
    format: wgpu::TextureFormat,
    blend: Option<wgpu::BlendState>,
) -> wgpu::RenderPipeline {
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(fragment),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module,
            entry_point: Some("vs_main"),
            buffers: &[],
            compilation_options: wgpu::PipelineCompilationOptions::default(),
        },
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: None,
        multisample: wgpu::MultisampleState::default(),
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some(fragment),
            targets: &[Some(wgpu::ColorTargetState {
                format,
                blend,
                write_mask: wgpu::ColorWrites::ALL,
            })],
            compilation_options: wgpu::PipelineCompilationOptions::default(),
        }),
        multiview_mask: None,
        cache: None,
    })
}

pub(super) fn make_bind_group(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    uniform_buf: &wgpu::Buffer,
    table_buf: &wgpu::Buffer,
    env_view: &wgpu::TextureView,
    env_sampler: &wgpu::Sampler,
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
            wgpu::BindGroupEntry {
                binding: 6,
                resource: wgpu::BindingResource::Sampler(env_sampler),
            },
        ],
    })
}

/// The box-filtered mip chain of an RGBA lat-long image (`width × height`, row-major): each
/// level halves both sides (at least 1), averaging 2×2 texels, wrapping in x. Level 0 first.
fn env_mip_chain(width: usize, height: usize, rgba: &[f32]) -> Vec<(usize, usize, Vec<f32>)> {
    let mut levels = vec![(width, height, rgba.to_vec())];
    while let Some((w, h, px)) = levels.last() {
        if *w == 1 && *h == 1 {
            break;
        }
        let (w, h) = (*w, *h);
        let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
        let mut out = vec![0.0f32; nw * nh * 4];
        for y in 0..nh {
            for x in 0..nw {
                let ys = [(2 * y).min(h - 1), (2 * y + 1).min(h - 1)];
                let xs = [(2 * x) % w, (2 * x + 1) % w];
                for c in 0..4 {
                    let mut sum = 0.0;
                    for yy in ys {
                        for xx in xs {
                            sum += px[(yy * w + xx) * 4 + c];
                        }
                    }
                    out[(y * nw + x) * 4 + c] = sum * 0.25;
                }
            }
        }
        levels.push((nw, nh, out));
    }
    levels
}

/// The environment as an Rgba16Float texture with its mip chain; returns the view and the
/// level count.
pub(super) fn create_env_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    width: u32,
    height: u32,
    rgba: &[f32],
) -> (wgpu::TextureView, u32) {
    let (width, height, data): (u32, u32, &[f32]) =
        if width == 0 || height == 0 || rgba.len() != (width * height * 4) as usize {
            (1, 1, &[0.0; 4])
        } else {
            (width, height, rgba)
        };
    let chain = env_mip_chain(width as usize, height as usize, data);
    let halves: Vec<u16> = chain
        .iter()
        .flat_map(|(_, _, px)| px.iter().map(|&v| f32_to_f16(v.max(0.0))))
        .collect();
    let levels = chain.len() as u32;
    let texture = device.create_texture_with_data(
        queue,
        &wgpu::TextureDescriptor {
            label: Some("sphere environment"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: levels,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba16Float,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        },
        wgpu::util::TextureDataOrder::LayerMajor,
        bytemuck::cast_slice(&halves),
    );
    (
        texture.create_view(&wgpu::TextureViewDescriptor::default()),
        levels,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every level of the mip chain keeps the image's mean (box filter of an even-sized image),
    /// and the chain ends at 1×1.
    #[test]
    fn mip_chain_preserves_the_mean() {
        let (w, h) = (16usize, 8usize);
        let px: Vec<f32> = (0..w * h * 4).map(|i| ((i * 37) % 11) as f32).collect();
        let chain = env_mip_chain(w, h, &px);
        assert_eq!(chain.last().map(|l| (l.0, l.1)), Some((1, 1)));
        assert_eq!(chain.len(), 5);
        let mean = |v: &[f32]| v.iter().step_by(4).sum::<f32>() / (v.len() / 4) as f32;
        let m0 = mean(&chain[0].2);
        for (lw, lh, l) in &chain {
            assert_eq!(l.len(), lw * lh * 4);
            assert!(
                (mean(l) - m0).abs() < 1e-4,
                "{lw}×{lh}: {} vs {m0}",
                mean(l)
            );
        }
    }
}
