//! The raymarch shader's bindings, one table ([`BINDINGS`]) for both sides:
//! the bind group layouts are made from it ([`create_layout`]) and so are
//! the shader's `@group @binding var` declarations ([`wgsl_bindings`], the
//! generated include `registry:bindings`). The slots are named after the
//! WGSL globals; tests/shader.rs checks the table against the shader's
//! reflection.

use super::gpu_data::RaymarchUniforms;

/// Format of the gradient-opacity volume: level 0's stored value (an
/// `R16Unorm` or `R32Float` texel, exact in f32) and half its central
/// differences (exact in f32 too), filterable with `FLOAT32_FILTERABLE` and
/// writable as storage everywhere. 16 bytes a voxel, made only for frames
/// with gradient opacity.
pub const GRADIENT_VOLUME_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;
/// Format of the light volume (filterable and writable as storage everywhere).
pub const LIGHT_VOLUME_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// The frame's (and the light volume's) bind group.
pub const GROUP_MAIN: u32 = 0;
/// A split stage 5's composite so far ([`PREVIOUS`]).
pub const GROUP_ACCUMULATION: u32 = 1;

/// `u`, the uniforms.
pub const UNIFORMS: u32 = 0;
pub const VOLUME_TEXTURE: u32 = 1;
pub const VOLUME_SAMPLER: u32 = 2;
pub const MACROCELLS: u32 = 3;
pub const LIGHT_VOLUME: u32 = 4;
/// `cs_light_volume`'s storage target.
pub const LIGHT_VOLUME_OUT: u32 = 5;
pub const VOLUME_LEVEL0: u32 = 6;
pub const LIGHT_REACH: u32 = 7;
pub const TF_TABLE: u32 = 8;
pub const F_RANGES: u32 = 9;
/// SPEC §8: the label volume.
pub const LABELS: u32 = 10;
/// `cs_gradient_volume`'s storage target.
pub const GRADIENT_OUT: u32 = 11;
/// SPEC §8: half the central differences per texel (gradient opacity).
pub const GRADIENT_VOLUME: u32 = 12;
/// SPEC §9 `jitter`: the blue-noise mask.
pub const BLUE_NOISE: u32 = 13;
/// In [`GROUP_ACCUMULATION`].
pub const PREVIOUS: u32 = 0;

/// What a binding holds: its wgpu binding type and its WGSL type both follow
/// from this.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Resource {
    /// `var<uniform>` of the uniform struct ([`RaymarchUniforms`]).
    Uniforms,
    /// A sampled texture (`texture_2d` or `texture_3d`; `u32` for a `Uint`
    /// sample type, `f32` otherwise).
    Texture(wgpu::TextureViewDimension, wgpu::TextureSampleType),
    /// A filtering sampler.
    Sampler,
    /// A compute pass's write-only 3D storage target of this format.
    Storage3d(wgpu::TextureFormat),
}

/// The raymarch's bind group layouts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// Group 0 of every frame's draws.
    Frame,
    /// `cs_light_volume`'s group 0.
    LightVolume,
    /// `cs_gradient_volume`'s group 0.
    GradientVolume,
    /// Group 1 of a multi-pass frame's draws (the composite so far).
    Accumulation,
}

impl Layout {
    fn label(self) -> &'static str {
        match self {
            Layout::Frame => "raymarch",
            Layout::LightVolume => "light volume",
            Layout::GradientVolume => "gradient volume",
            Layout::Accumulation => "raymarch accumulation",
        }
    }

    /// The shader stages that read its bindings.
    fn visibility(self) -> wgpu::ShaderStages {
        match self {
            Layout::Frame | Layout::Accumulation => wgpu::ShaderStages::FRAGMENT,
            Layout::LightVolume | Layout::GradientVolume => wgpu::ShaderStages::COMPUTE,
        }
    }
}

/// One binding of the shader.
#[derive(Clone, Copy, Debug)]
pub struct Binding {
    /// The WGSL global.
    pub global: &'static str,
    pub group: u32,
    pub binding: u32,
    pub resource: Resource,
    /// The layouts that hold it.
    pub layouts: &'static [Layout],
    /// The comment above its WGSL declaration, a line each.
    pub doc: &'static [&'static str],
}

const FILTERABLE: wgpu::TextureSampleType = wgpu::TextureSampleType::Float { filterable: true };
const UNFILTERABLE: wgpu::TextureSampleType = wgpu::TextureSampleType::Float { filterable: false };
const UINT: wgpu::TextureSampleType = wgpu::TextureSampleType::Uint;
const D2: wgpu::TextureViewDimension = wgpu::TextureViewDimension::D2;
const D3: wgpu::TextureViewDimension = wgpu::TextureViewDimension::D3;

/// Every binding of the raymarch shader, in the order the WGSL declares them
/// (each layout holds its rows in this order).
pub const BINDINGS: [Binding; 15] = {
    use Layout::{Accumulation, Frame, GradientVolume, LightVolume};
    const fn row(
        global: &'static str,
        (group, binding): (u32, u32),
        resource: Resource,
        layouts: &'static [Layout],
        doc: &'static [&'static str],
    ) -> Binding {
        Binding { global, group, binding, resource, layouts, doc }
    }
    [
        row("u", (GROUP_MAIN, UNIFORMS), Resource::Uniforms, &[Frame, LightVolume], &[]),
        row("volume_texture", (GROUP_MAIN, VOLUME_TEXTURE), Resource::Texture(D3, FILTERABLE), &[Frame, LightVolume], &[]),
        row("volume_sampler", (GROUP_MAIN, VOLUME_SAMPLER), Resource::Sampler, &[Frame, LightVolume], &[]),
        row(
            "macrocells",
            (GROUP_MAIN, MACROCELLS),
            Resource::Texture(D3, UINT),
            &[Frame],
            &[
                "Per macrocell (core/src/volume/macrocells.rs, gpu_cells): bits 0-7 the Chebyshev",
                "distance in cells to the nearest occupied one: 0 = occupied (some sample in",
                "it may be non-zero); d > 0 = every cell within d - 1 of it is empty. Bits",
                "8-31 of an occupied cell: the box inside it where samples can be non-zero,",
                "six 4-bit fields (lo xyz, hi xyz) in eighths of the cell edge.",
            ],
        ),
        row(
            "light_volume",
            (GROUP_MAIN, LIGHT_VOLUME),
            Resource::Texture(D3, FILTERABLE),
            &[Frame],
            &["Fast mode: illumination exp(-shadow) at light-volume cell centres (in .r)."],
        ),
        row(
            "volume_level0",
            (GROUP_MAIN, VOLUME_LEVEL0),
            Resource::Texture(D3, FILTERABLE),
            &[Frame, GradientVolume],
            &["Level 0 alone: primary samples read this view (a software sampler skips", "mip selection on a one-level view)."],
        ),
        row(
            "light_reach",
            (GROUP_MAIN, LIGHT_REACH),
            Resource::Texture(D3, UNFILTERABLE),
            &[Frame, LightVolume],
            &[
                "Per cell of the shadow mip level: the distance along the light past which",
                "every shadow sample is transparent (core/src/volume/light_reach.rs).",
            ],
        ),
        row(
            "tf_table",
            (GROUP_MAIN, TF_TABLE),
            Resource::Texture(D2, UNFILTERABLE),
            &[Frame, LightVolume],
            &[
                "The TF table (scalar volumes): (rgb, A) at x = i / tf_last, read with",
                "textureLoad and interpolated linearly between neighbouring entries.",
            ],
        ),
        row(
            "f_ranges",
            (GROUP_MAIN, F_RANGES),
            Resource::Texture(D3, UNFILTERABLE),
            &[Frame],
            &[
                "Per macrocell (core/src/volume/f_ranges.rs): [min, max] of f_order over every",
                "sample the cell can hold, widened for rounding, in .rg, and in .ba the same for",
                "the coarse cell of 4^3 cells that holds it (half floats, rounded outwards); MIP",
                "and MinIP skip by them.",
            ],
        ),
        row(
            "labels",
            (GROUP_MAIN, LABELS),
            Resource::Texture(D3, UINT),
            &[Frame, LightVolume],
            &["SPEC §8: the label of each level-0 voxel (a 1^3 zero without a label volume)."],
        ),
        row(
            "gradient_volume",
            (GROUP_MAIN, GRADIENT_VOLUME),
            Resource::Texture(D3, FILTERABLE),
            &[Frame],
            &[
                "SPEC §8: per texel of level 0, its stored value in .r and half its central",
                "differences one texel apart on each axis, indices clamped, in .gba",
                "(cs_gradient_volume fills it; gradient opacity's primary samples read it).",
            ],
        ),
        row(
            "blue_noise",
            (GROUP_MAIN, BLUE_NOISE),
            Resource::Texture(D2, UNFILTERABLE),
            &[Frame],
            &[
                "SPEC §9 jitter: the void-and-cluster mask of core/src/blue_noise.rs, one",
                "sample offset (rank + 0.5) / 4096 per texel, tiled over the image.",
            ],
        ),
        row(
            "gradient_out",
            (GROUP_MAIN, GRADIENT_OUT),
            Resource::Storage3d(GRADIENT_VOLUME_FORMAT),
            &[GradientVolume],
            &["cs_gradient_volume writes it here."],
        ),
        row(
            "light_volume_out",
            (GROUP_MAIN, LIGHT_VOLUME_OUT),
            Resource::Storage3d(LIGHT_VOLUME_FORMAT),
            &[LightVolume],
            &["cs_light_volume writes the light volume here."],
        ),
        row(
            "previous",
            (GROUP_ACCUMULATION, PREVIOUS),
            Resource::Texture(D2, UNFILTERABLE),
            &[Accumulation],
            &["A split stage 5 (fs_segment, fs_resolve): the composite so far, per pixel", "(alpha < 0 marks a ray that misses the box)."],
        ),
    ]
};

impl Resource {
    /// Its layout entry's binding type.
    fn binding_type(self) -> wgpu::BindingType {
        match self {
            Resource::Uniforms => wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: wgpu::BufferSize::new(std::mem::size_of::<RaymarchUniforms>() as u64),
            },
            Resource::Texture(view_dimension, sample_type) => {
                wgpu::BindingType::Texture { sample_type, view_dimension, multisampled: false }
            }
            Resource::Sampler => wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
            Resource::Storage3d(format) => wgpu::BindingType::StorageTexture {
                access: wgpu::StorageTextureAccess::WriteOnly,
                format,
                view_dimension: wgpu::TextureViewDimension::D3,
            },
        }
    }

    /// Its WGSL declaration after `var`: the address space and type.
    fn wgsl(self, global: &str) -> String {
        match self {
            Resource::Uniforms => format!("<uniform> {global}: Uniforms"),
            Resource::Texture(dimension, sample_type) => {
                let dim = match dimension {
                    wgpu::TextureViewDimension::D2 => "2d",
                    wgpu::TextureViewDimension::D3 => "3d",
                    other => unimplemented!("a {other:?} texture in the raymarch shader"),
                };
                let scalar = if sample_type == UINT { "u32" } else { "f32" };
                format!(" {global}: texture_{dim}<{scalar}>")
            }
            Resource::Sampler => format!(" {global}: sampler"),
            Resource::Storage3d(format) => {
                let format = match format {
                    wgpu::TextureFormat::Rgba16Float => "rgba16float",
                    wgpu::TextureFormat::Rgba32Float => "rgba32float",
                    wgpu::TextureFormat::Rgba8Unorm => "rgba8unorm",
                    other => unimplemented!("WGSL's name of {other:?}"),
                };
                format!(" {global}: texture_storage_3d<{format}, write>")
            }
        }
    }
}

/// The entries of `layout`: the rows of [`BINDINGS`] it holds, visible to its stages.
pub fn layout_entries(layout: Layout) -> Vec<wgpu::BindGroupLayoutEntry> {
    BINDINGS
        .iter()
        .filter(|b| b.layouts.contains(&layout))
        .map(|b| wgpu::BindGroupLayoutEntry {
            binding: b.binding,
            visibility: layout.visibility(),
            ty: b.resource.binding_type(),
            count: None,
        })
        .collect()
}

/// The bind group layout `layout`.
pub fn create_layout(device: &wgpu::Device, layout: Layout) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some(layout.label()), entries: &layout_entries(layout) })
}

/// The shader's declarations of [`BINDINGS`], as WGSL (the generated
/// include `registry:bindings`).
pub fn wgsl_bindings() -> String {
    let mut out = String::new();
    for b in &BINDINGS {
        for line in b.doc {
            out.push_str(&format!("// {line}\n"));
        }
        out.push_str(&format!("@group({}) @binding({}) var{};\n", b.group, b.binding, b.resource.wgsl(b.global)));
    }
    out
}
