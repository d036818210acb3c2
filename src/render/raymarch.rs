//! The raymarch pass: its pipelines (from `shaders/raymarch.wgsl` and the
//! modules it includes under `shaders/raymarch/`, joined by
//! [`super::shader_lib`]: the frame and the fast mode's light-volume compute)
//! and the per-view uniforms, light volume and bind groups.

use super::RenderError;
use super::fullscreen::{MAIN_ENTRIES, begin_pass, fullscreen_pipeline};
use super::gpu_data::{self, RaymarchUniforms};
use super::segments::SegmentPlan;
use super::shader_lib;
use super::volume_texture::{MacrocellTexture, VolumeSkip, VolumeTexture, cell_index, upload_grids, upload_words};
use crate::cut::Labels;
use crate::cut::labels::LabelTable;
use crate::params::{Classification, Mode, RenderParams, Skipping, Stage, Transfer};
use crate::registry;
use crate::volume::light_reach::{LightReach, ReachOccupancy};
use crate::volume::macrocells::CELL_SIZES;
use crate::volume::scalar_skip::{TfLookup, TfOccupancy};

/// The shader's entry file, under `shaders/` (it includes the rest).
pub const SHADER_ENTRY: &str = "raymarch.wgsl";
/// The shader as built into the binary: [`SHADER_ENTRY`] joined with what it
/// includes from [`shader_lib::BUILTIN_FILES`] (on first use). It derefs to
/// the joined WGSL.
pub const SHADER_SOURCE: BuiltinShader = BuiltinShader;
/// Where the shader's entry file lives in the source tree (hot reload, error
/// messages); its modules are beside it in `shaders/raymarch/`.
pub const SHADER_PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/raymarch.wgsl");

/// The built-in shader's joined source ([`SHADER_SOURCE`]).
#[derive(Clone, Copy, Debug)]
pub struct BuiltinShader;

impl std::ops::Deref for BuiltinShader {
    type Target = str;
    fn deref(&self) -> &str {
        static JOINED: std::sync::LazyLock<String> = std::sync::LazyLock::new(|| {
            // tests/shader.rs and shader_lib's tests resolve the same table.
            shader_lib::resolve_builtin(SHADER_ENTRY).unwrap_or_else(|e| panic!("built-in shader: {e}")).source
        });
        &JOINED
    }
}

impl AsRef<str> for BuiltinShader {
    fn as_ref(&self) -> &str {
        self
    }
}

/// The raymarch shader's binding slots, named after its WGSL globals
/// (`shaders/raymarch/prelude.wgsl`); tests/shader.rs checks them against the
/// shader's reflection.
pub mod slots {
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
    /// In [`GROUP_ACCUMULATION`].
    pub const PREVIOUS: u32 = 0;

    /// (WGSL global, group, binding) of every binding of the shader.
    pub const BY_GLOBAL: [(&str, u32, u32); 14] = [
        ("u", GROUP_MAIN, UNIFORMS),
        ("volume_texture", GROUP_MAIN, VOLUME_TEXTURE),
        ("volume_sampler", GROUP_MAIN, VOLUME_SAMPLER),
        ("macrocells", GROUP_MAIN, MACROCELLS),
        ("light_volume", GROUP_MAIN, LIGHT_VOLUME),
        ("light_volume_out", GROUP_MAIN, LIGHT_VOLUME_OUT),
        ("volume_level0", GROUP_MAIN, VOLUME_LEVEL0),
        ("light_reach", GROUP_MAIN, LIGHT_REACH),
        ("tf_table", GROUP_MAIN, TF_TABLE),
        ("f_ranges", GROUP_MAIN, F_RANGES),
        ("labels", GROUP_MAIN, LABELS),
        ("gradient_out", GROUP_MAIN, GRADIENT_OUT),
        ("gradient_volume", GROUP_MAIN, GRADIENT_VOLUME),
        ("previous", GROUP_ACCUMULATION, PREVIOUS),
    ];
}
/// Format of the gradient-opacity volume: half the central differences of the
/// stored values, in float (filterable, and writable as storage everywhere).
const GRADIENT_VOLUME_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
/// Format of the light volume (filterable and writable as storage everywhere).
const LIGHT_VOLUME_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// Workgroup size of `cs_light_volume` (x, y; z is 1): 8 wide so software
/// rasterisers fill their SIMD lanes along x.
const LIGHT_WORKGROUP: [u32; 2] = [8, 8];

/// Checks WGSL with naga, the same front end wgpu uses, so a broken shader
/// gives a readable error instead of a device error; returns the module. For
/// a joined source ([`shader_lib`]) the error starts with the file and line
/// of the first error, and naga's locations name their files.
pub fn validate_wgsl(source: &str, path: &str) -> Result<naga::Module, RenderError> {
    let module =
        naga::front::wgsl::parse_str(source).map_err(|e| shader_error(source, path, e.location(source), e.emit_to_string(source)))?;
    naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::empty())
        .validate(&module)
        .map_err(|e| shader_error(source, path, e.location(source), e.emit_to_string(source)))?;
    Ok(module)
}

fn shader_error(source: &str, path: &str, location: Option<naga::SourceLocation>, emitted: String) -> RenderError {
    let place = location.and_then(|l| {
        let (file, line) = shader_lib::origin(source, l.line_number as usize)?;
        Some(format!("{file}:{line}:{}: ", l.line_position))
    });
    RenderError::Shader {
        path: path.to_owned(),
        message: format!("{}{}", place.unwrap_or_default(), shader_lib::relocate(source, &emitted)),
    }
}

/// The raymarch shader's entry points. The split stage 5's are compiled only
/// when a frame needs them, so a shader without them is refused up front.
const ENTRY_POINTS: [&str; 6] = ["vs_main", "fs_main", "vs_segment", "fs_segment", "fs_resolve", "cs_light_volume"];

/// [`validate_wgsl`] for the raymarch shader: also every entry point it needs.
pub fn validate_raymarch_wgsl(source: &str, path: &str) -> Result<naga::Module, RenderError> {
    let module = validate_wgsl(source, path)?;
    if let Some(missing) = ENTRY_POINTS.iter().find(|&&name| !module.entry_points.iter().any(|e| e.name == name)) {
        let message = format!("no entry point `{missing}` (the raymarch shader needs {})", ENTRY_POINTS.join(", "));
        return Err(RenderError::Shader { path: path.to_owned(), message });
    }
    Ok(module)
}

fn uniform_entry(binding: u32, visibility: wgpu::ShaderStages) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: wgpu::BufferSize::new(std::mem::size_of::<RaymarchUniforms>() as u64),
        },
        count: None,
    }
}

fn texture_entry(binding: u32, visibility: wgpu::ShaderStages, sample_type: wgpu::TextureSampleType) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Texture { sample_type, view_dimension: wgpu::TextureViewDimension::D3, multisampled: false },
        count: None,
    }
}

/// A compute pass's write-only 3D storage target of `format`.
fn storage_entry(binding: u32, format: wgpu::TextureFormat) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::StorageTexture {
            access: wgpu::StorageTextureAccess::WriteOnly,
            format,
            view_dimension: wgpu::TextureViewDimension::D3,
        },
        count: None,
    }
}

/// The classification table ([`classification_table`]): a 2D `Rgba32Float` image, read with `textureLoad`.
fn table_entry(binding: u32, visibility: wgpu::ShaderStages) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: false },
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        },
        count: None,
    }
}

fn sampler_entry(binding: u32, visibility: wgpu::ShaderStages) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry { binding, visibility, ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering), count: None }
}

/// What selects a raymarch pipeline: the shader's pipeline constants.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct VariantKey {
    pub stage: Stage,
    pub mode: Mode,
    pub skip_range: bool,
    pub skip_cells: bool,
    /// The registry's switch keys that are on ([`registry::Shader::Switch`]):
    /// bit i for the i-th of [`registry::switch_rows`].
    pub switches: u32,
    /// A pass of a split stage 5 (`vs_segment` + `fs_segment` into RGBA32F).
    pub segment: bool,
    /// A scalar volume: samples go through the TF (SPEC §6).
    pub scalar: bool,
    /// SPEC §8: a label volume, or `labels.only`, marks the samples.
    pub labels: bool,
    /// SPEC §8: a scalar volume's gradient-opacity curve.
    pub gradient_opacity: bool,
    /// SPEC §9: stages 3-5 of a scalar volume classify segments.
    pub preintegrated: bool,
    /// Out-of-core ([`super::slabs`]): a pass over one slab of level 0.
    pub subvolume: bool,
}

/// Where a split stage 5 keeps the composite between passes.
const ACCUMULATION_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;

impl VariantKey {
    /// The variant `params` render with on a volume of this kind; the naive
    /// mode gets no acceleration, and the stages of SPEC §7 none yet either
    /// (their faithful mode runs the naive loop: bit-identical by construction).
    pub fn of(params: &RenderParams, scalar: bool, has_labels: bool) -> Self {
        let accel = &params.accel;
        let accelerated = params.mode != Mode::Naive;
        // MIP and MinIP skip by their f ranges instead (in the shader, MODE),
        // and an RGBA MIP by its occupied span too (see `projection`).
        let skips = accelerated && (!matches!(params.stage, Stage::Mip | Stage::Minip) || (params.stage == Stage::Mip && !scalar));
        // A pre-integrated segment between two samples in empty cells can
        // still cross values the TF shows: no cell or range skipping there
        // (the lossless termination test stays).
        let preintegrated = scalar && params.classification == Classification::Preintegrated && Self::classifies_segments(params.stage);
        let skips = skips && !preintegrated;
        Self {
            stage: params.stage,
            mode: params.mode,
            skip_range: skips && matches!(accel.skipping, Skipping::Range | Skipping::Both),
            skip_cells: skips && params.stage != Stage::Mip && matches!(accel.skipping, Skipping::Cells | Skipping::Both),
            switches: Self::switches_of(params, scalar),
            segment: SegmentPlan::of(params).is_some(),
            scalar,
            labels: has_labels || params.labels.only,
            gradient_opacity: scalar && params.transfer.gradient_opacity.is_some(),
            preintegrated,
            subvolume: false,
        }
    }

    /// This variant as a pass over one slab ([`super::slabs`]).
    pub fn in_slabs(self) -> Self {
        Self { segment: true, subvolume: true, ..self }
    }

    /// The stages that pre-integration changes (SPEC §9): those that sum or
    /// composite samples. MIP, MinIP and iso pick one sample and stay as they are.
    pub fn classifies_segments(stage: Stage) -> bool {
        matches!(stage, Stage::Average | Stage::Composite | Stage::Shadows)
    }

    fn switches_of(params: &RenderParams, scalar: bool) -> u32 {
        let mut bits = 0;
        for (bit, row) in registry::switch_rows().enumerate() {
            let registry::Shader::Switch { applies } = row.shader else { unreachable!("switch_rows") };
            if row.get(params) == Some(registry::Value::Bool(true)) && applies(params, scalar) {
                bits |= 1 << bit;
            }
        }
        bits
    }

    fn constants(&self) -> Vec<(String, f64)> {
        let flag = |b: bool| if b { 1.0 } else { 0.0 };
        let mut constants = vec![
            ("STAGE".to_owned(), gpu_data::stage_index(self.stage) as f64),
            ("MODE".to_owned(), gpu_data::mode_index(self.mode) as f64),
            ("SKIP_RANGE".to_owned(), flag(self.skip_range)),
            ("SKIP_CELLS".to_owned(), flag(self.skip_cells)),
            ("SCALAR".to_owned(), flag(self.scalar)),
            ("LABELS".to_owned(), flag(self.labels)),
            ("GRADIENT_OPACITY".to_owned(), flag(self.gradient_opacity)),
            ("PREINTEGRATED".to_owned(), flag(self.preintegrated)),
            ("SUBVOLUME".to_owned(), flag(self.subvolume)),
        ];
        for (bit, row) in registry::switch_rows().enumerate() {
            constants.push((row.shader_name(), flag(self.switches & (1 << bit) != 0)));
        }
        constants
    }
}

/// The raymarch pipelines, one per [`VariantKey`], compiled on first use from
/// one shader module with its pipeline constants.
pub struct RaymarchPipeline {
    module: wgpu::ShaderModule,
    layout: wgpu::PipelineLayout,
    variants: std::sync::Mutex<std::collections::HashMap<VariantKey, wgpu::RenderPipeline>>,
    /// A split stage 5: group 0 and the previous pass's composite (group 1).
    segment_layout: wgpu::PipelineLayout,
    pub accumulation_layout: wgpu::BindGroupLayout,
    /// The last step of a split stage 5 or of slab passes (`fs_resolve`),
    /// compiled on first use: for the composite (0), stage 3's sum (1) and
    /// the stages that pick one sample (2).
    resolve: [std::sync::OnceLock<wgpu::RenderPipeline>; 3],
    pub bind_group_layout: wgpu::BindGroupLayout,
    /// `cs_light_volume` for RGBA (0) and scalar (1) volumes.
    pub light_pipelines: [wgpu::ComputePipeline; 2],
    /// The same for a volume held in slabs (SUBVOLUME: the coarse levels' own
    /// texture), compiled on first use.
    light_slab_pipelines: std::sync::OnceLock<[wgpu::ComputePipeline; 2]>,
    light_layout: wgpu::PipelineLayout,
    pub light_bind_group_layout: wgpu::BindGroupLayout,
    /// `cs_gradient_volume`: the gradient-opacity volume of a scalar volume.
    pub gradient_pipeline: wgpu::ComputePipeline,
    pub gradient_bind_group_layout: wgpu::BindGroupLayout,

    pub target_format: wgpu::TextureFormat,
}

impl RaymarchPipeline {
    /// Builds the pipelines from WGSL `source` (validated first) for targets of `target_format`.
    pub fn new(device: &wgpu::Device, source: &str, path: &str, target_format: wgpu::TextureFormat) -> Result<Self, RenderError> {
        validate_raymarch_wgsl(source, path)?;
        // Anything naga let through but the backend refuses is caught here
        // instead of becoming an uncaptured device error.
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("raymarch"),
            source: wgpu::ShaderSource::Wgsl(source.into()),
        });
        let float = wgpu::TextureSampleType::Float { filterable: true };
        let unfilterable = wgpu::TextureSampleType::Float { filterable: false };
        let fragment = wgpu::ShaderStages::FRAGMENT;
        let bind_group_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("raymarch"),
            entries: &[
                uniform_entry(slots::UNIFORMS, fragment),
                texture_entry(slots::VOLUME_TEXTURE, fragment, float),
                sampler_entry(slots::VOLUME_SAMPLER, fragment),
                texture_entry(slots::MACROCELLS, fragment, wgpu::TextureSampleType::Uint),
                texture_entry(slots::LIGHT_VOLUME, fragment, float),
                texture_entry(slots::VOLUME_LEVEL0, fragment, float),
                texture_entry(slots::LIGHT_REACH, fragment, unfilterable),
                table_entry(slots::TF_TABLE, fragment),
                texture_entry(slots::F_RANGES, fragment, unfilterable),
                texture_entry(slots::LABELS, fragment, wgpu::TextureSampleType::Uint),
                texture_entry(slots::GRADIENT_VOLUME, fragment, float),
            ],
        });
        let compute = wgpu::ShaderStages::COMPUTE;
        let light_bind_group_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("light volume"),
            entries: &[
                uniform_entry(slots::UNIFORMS, compute),
                texture_entry(slots::VOLUME_TEXTURE, compute, float),
                sampler_entry(slots::VOLUME_SAMPLER, compute),
                texture_entry(slots::LIGHT_REACH, compute, unfilterable),
                table_entry(slots::TF_TABLE, compute),
                texture_entry(slots::LABELS, compute, wgpu::TextureSampleType::Uint),
                storage_entry(slots::LIGHT_VOLUME_OUT, LIGHT_VOLUME_FORMAT),
            ],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("raymarch"),
            bind_group_layouts: &[Some(&bind_group_layout)],
            immediate_size: 0,
        });
        let accumulation_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("raymarch accumulation"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: slots::PREVIOUS,
                visibility: fragment,
                ty: wgpu::BindingType::Texture {
                    sample_type: unfilterable,
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            }],
        });
        let segment_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("raymarch segment"),
            bind_group_layouts: &[Some(&bind_group_layout), Some(&accumulation_layout)],
            immediate_size: 0,
        });
        let light_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("light volume"),
            bind_group_layouts: &[Some(&light_bind_group_layout)],
            immediate_size: 0,
        });
        let light_pipelines = [false, true].map(|scalar| light_pipeline(device, &module, &light_layout, scalar, false));
        let gradient_bind_group_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("gradient volume"),
            entries: &[texture_entry(slots::VOLUME_LEVEL0, compute, float), storage_entry(slots::GRADIENT_OUT, GRADIENT_VOLUME_FORMAT)],
        });
        let gradient_pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("gradient volume"),
            layout: Some(&device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("gradient volume"),
                bind_group_layouts: &[Some(&gradient_bind_group_layout)],
                immediate_size: 0,
            })),
            module: &module,
            entry_point: Some("cs_gradient_volume"),
            compilation_options: Default::default(),
            cache: None,
        });
        let this = Self {
            module,
            layout,
            variants: Default::default(),
            segment_layout,
            accumulation_layout,
            resolve: Default::default(),
            bind_group_layout,
            light_pipelines,
            light_slab_pipelines: Default::default(),
            light_layout,
            light_bind_group_layout,
            gradient_pipeline,
            gradient_bind_group_layout,
            target_format,
        };
        // Compile one variant now so a shader the backend refuses fails here.
        this.variant(device, &VariantKey::of(&RenderParams { stage: Stage::Shadows, ..RenderParams::default() }, false, false));
        if let Some(error) = pollster::block_on(scope.pop()) {
            return Err(RenderError::Shader { path: path.to_owned(), message: error.to_string() });
        }
        Ok(this)
    }

    /// The pipeline of one variant (compiled on first use).
    pub fn variant(&self, device: &wgpu::Device, key: &VariantKey) -> wgpu::RenderPipeline {
        let mut variants = self.variants.lock().unwrap_or_else(|p| p.into_inner());
        variants
            .entry(*key)
            .or_insert_with(|| {
                let label = format!("raymarch {} {}", key.stage.name(), key.mode.name());
                let named = key.constants();
                let constants: Vec<(&str, f64)> = named.iter().map(|(name, value)| (name.as_str(), *value)).collect();
                if key.segment {
                    let label = format!("{label} segment");
                    let entries = ["vs_segment", "fs_segment"];
                    fullscreen_pipeline(device, &label, &self.module, &self.segment_layout, &constants, ACCUMULATION_FORMAT, entries)
                } else {
                    fullscreen_pipeline(device, &label, &self.module, &self.layout, &constants, self.target_format, MAIN_ENTRIES)
                }
            })
            .clone()
    }

    /// The pipeline that puts a split stage 5's composite over the background
    /// (or, for `stage` 3, clamps the sum of slab passes).
    fn resolve(&self, device: &wgpu::Device, stage: Stage) -> &wgpu::RenderPipeline {
        let (kind, stage) = match stage {
            Stage::Composite | Stage::Shadows => (0, Stage::Shadows),
            Stage::Average => (1, Stage::Average),
            _ => (2, Stage::Mip),
        };
        self.resolve[kind].get_or_init(|| {
            let entries = ["vs_main", "fs_resolve"];
            let constants = [("STAGE", gpu_data::stage_index(stage) as f64)];
            fullscreen_pipeline(device, "raymarch resolve", &self.module, &self.segment_layout, &constants, self.target_format, entries)
        })
    }

    /// `cs_light_volume` for a volume of this kind, held whole or in slabs.
    fn light_pipeline(&self, device: &wgpu::Device, scalar: bool, slabs: bool) -> &wgpu::ComputePipeline {
        if !slabs {
            return &self.light_pipelines[usize::from(scalar)];
        }
        let pipelines = self
            .light_slab_pipelines
            .get_or_init(|| [false, true].map(|scalar| light_pipeline(device, &self.module, &self.light_layout, scalar, true)));
        &pipelines[usize::from(scalar)]
    }

    /// The built-in shader.
    pub fn builtin(device: &wgpu::Device, target_format: wgpu::TextureFormat) -> Result<Self, RenderError> {
        Self::new(device, &SHADER_SOURCE, SHADER_PATH, target_format)
    }
}

/// `cs_light_volume` with its constants.
fn light_pipeline(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    layout: &wgpu::PipelineLayout,
    scalar: bool,
    subvolume: bool,
) -> wgpu::ComputePipeline {
    let flag = |b: bool| if b { 1.0 } else { 0.0 };
    let constants = [("SCALAR", flag(scalar)), ("SUBVOLUME", flag(subvolume))];
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(if scalar { "light volume (scalar)" } else { "light volume" }),
        layout: Some(layout),
        module,
        entry_point: Some("cs_light_volume"),
        compilation_options: wgpu::PipelineCompilationOptions { constants: &constants, ..Default::default() },
        cache: None,
    })
}

/// What the light volume was last built from; a change rebuilds it.
#[derive(Clone, Copy, PartialEq)]
struct LightKey {
    /// Which TF the shadow samples were classified with ([`TransferState::generation`]).
    transfer: u64,
    density: u32,
    light_dir: [u32; 3],
    shadow_steps: u32,
    shadow_mip: u32,
    size: u32,
}

impl LightKey {
    fn of(params: &RenderParams, uniforms: &RaymarchUniforms, transfer: u64) -> Self {
        Self {
            transfer,
            density: params.density.to_bits(),
            light_dir: uniforms.light_dir.to_array().map(f32::to_bits),
            shadow_steps: params.shadow_steps,
            shadow_mip: uniforms.shadow_mip.to_bits(),
            size: params.accel.light_volume_size,
        }
    }
}

struct LightVolume {
    view: wgpu::TextureView,
    size: u32,
}

/// What the light reach was last built from.
#[derive(Clone, Copy, PartialEq)]
struct ReachKey {
    transfer: u64,
    light_dir: [u32; 3],
    shadow_mip: u32,
}

/// The light reach of the shadow mip level on the GPU (`R32Float`).
struct ReachTexture {
    texture: wgpu::Texture,
    view: wgpu::TextureView,
    dims: [u32; 3],
}

fn create_reach_texture(device: &wgpu::Device, dims: [u32; 3]) -> ReachTexture {
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("light reach"),
        size: wgpu::Extent3d { width: dims[0], height: dims[1], depth_or_array_layers: dims[2] },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D3,
        format: wgpu::TextureFormat::R32Float,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    ReachTexture { view: texture.create_view(&Default::default()), texture, dims }
}

/// A gradient-opacity volume of `dims` texels (texture and view).
fn create_gradient_volume(device: &wgpu::Device, dims: [u32; 3]) -> (wgpu::Texture, wgpu::TextureView) {
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("gradient volume"),
        size: wgpu::Extent3d { width: dims[0], height: dims[1], depth_or_array_layers: dims[2] },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D3,
        format: GRADIENT_VOLUME_FORMAT,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::STORAGE_BINDING,
        view_formats: &[],
    });
    let view = texture.create_view(&Default::default());
    (texture, view)
}

fn create_light_volume(device: &wgpu::Device, size: u32) -> LightVolume {
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("light volume"),
        size: wgpu::Extent3d { width: size, height: size, depth_or_array_layers: size },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D3,
        format: LIGHT_VOLUME_FORMAT,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::STORAGE_BINDING,
        view_formats: &[],
    });
    LightVolume { view: texture.create_view(&Default::default()), size }
}

/// What a TF table and grids were built from.
#[derive(Clone, PartialEq)]
struct TransferKey {
    transfer: Transfer,
    range: [u32; 2],
}

/// One view's transfer function on the GPU: the table (`Rgba32Float`,
/// [`gpu_data::TF_TABLE_SIZE`] wide, the rows of [`classification_table`]) and, for a scalar volume, the skipping
/// grids that follow it ([`crate::volume::scalar_skip`]). A TF edit rebuilds
/// the table and the occupancy of the smallest macrocells; the macrocell grid
/// of a size and the light-reach occupancy of a level are derived (and kept)
/// when a frame first needs them. An RGBA volume gets a one-entry placeholder
/// table and uses the volume's own grids.
struct TransferState {
    key: Option<TransferKey>,
    /// Bumped on every rebuild: the light volume and reach follow it.
    generation: u64,
    /// The labels the table holds (`None`: no label rows).
    label_key: Option<LabelKey>,
    view: wgpu::TextureView,
    /// Scalar volumes: this TF's occupancy of the volume's cells.
    occupancy: Option<TfOccupancy>,
    /// Scalar volumes with labels: the TF's occupancy less the cells whose
    /// labels are all hidden (SPEC §8), which the macrocell grids follow.
    cut_occupancy: Option<TfOccupancy>,
    /// Scalar volumes: level 0's macrocell grids for this TF, per size in
    /// [`CELL_SIZES`], each made when first bound.
    macrocell_grids: [Option<MacrocellTexture>; CELL_SIZES.len()],
    /// Scalar volumes: the light-reach occupancy of each level for this TF,
    /// each made when stage 5 first reads it.
    shadow_grids: Vec<Option<ReachOccupancy>>,
    /// CPU time of the last rebuild (the table, the occupancy and the grid of
    /// the size in use).
    build_ms: f64,
}

/// The TF table's texels: `(rgb(x), A(x))` at `x = i / (n - 1)`.
pub fn transfer_table(transfer: &Transfer, entries: u32) -> Vec<[f32; 4]> {
    let last = (entries - 1) as f32;
    (0..entries)
        .map(|i| {
            let x = i as f32 / last;
            let rgb = transfer.rgb_at(x);
            [rgb.x, rgb.y, rgb.z, transfer.alpha_at(x)]
        })
        .collect()
}

/// The classification table's texels, `entries` a row: row 0 the TF
/// ([`transfer_table`]; zeros for an RGBA volume), row 1 the gradient-opacity
/// factor in `.a` at `g = i / (n - 1)` (SPEC §8; 1 without the curve), row 2
/// the TF's running integral for pre-integration (SPEC §9,
/// [`crate::preintegration::running_table`]), and with labels, rows 3 and on
/// label `l`'s (colour, `k_l`) at `l` (SPEC §8).
pub fn classification_table(transfer: Option<&Transfer>, labels: Option<&LabelTable>, entries: u32) -> (Vec<[f32; 4]>, u32) {
    let n = entries as usize;
    let mut texels = match transfer {
        Some(t) => transfer_table(t, entries),
        None => vec![[0.0; 4]; n],
    };
    let last = (entries - 1) as f32;
    texels.extend((0..entries).map(|i| [0.0, 0.0, 0.0, transfer.map_or(1.0, |t| t.gradient_factor_at(i as f32 / last))]));
    match transfer {
        Some(t) => texels.extend(crate::preintegration::running_table(t, entries)),
        None => texels.extend(std::iter::repeat_n([0.0; 4], n)),
    }
    if let Some(table) = labels {
        let rows = table.factor.len().div_ceil(n);
        texels.extend((0..rows * n).map(|l| match table.factor.get(l) {
            Some(&k) => {
                let c = table.color[l];
                [c[0], c[1], c[2], k]
            }
            None => [0.0, 0.0, 0.0, 1.0],
        }));
    }
    let rows = (texels.len() / n) as u32;
    (texels, rows)
}

fn create_table(device: &wgpu::Device, queue: &wgpu::Queue, texels: &[[f32; 4]], rows: u32) -> wgpu::TextureView {
    let size = wgpu::Extent3d { width: texels.len() as u32 / rows, height: rows, depth_or_array_layers: 1 };
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("transfer function"),
        size,
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba32Float,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    queue.write_texture(
        texture.as_image_copy(),
        bytemuck::cast_slice(texels),
        wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(16 * size.width), rows_per_image: Some(rows) },
        size,
    );
    texture.create_view(&Default::default())
}

/// What the classification table was built from besides the TF: the labels
/// and the largest label value.
#[derive(Clone, PartialEq)]
struct LabelKey {
    labels: Labels,
    label_max: u32,
}

impl TransferState {
    fn placeholder(device: &wgpu::Device, queue: &wgpu::Queue) -> Self {
        let view = create_table(device, queue, &[[0.0; 4]], 1);
        Self {
            key: None,
            label_key: None,
            generation: 0,
            view,
            occupancy: None,
            cut_occupancy: None,
            macrocell_grids: Default::default(),
            shadow_grids: Vec::new(),
            build_ms: 0.0,
        }
    }

    /// Rebuilds the table and the occupancy when the TF or its range changed,
    /// and makes the macrocell grid of `cell` voxels when it is missing;
    /// returns whether anything bound was replaced.
    fn update(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, volume: &VolumeTexture, params: &RenderParams, cell: u32) -> bool {
        let start = std::time::Instant::now();
        let wants_labels = volume.label_max.is_some() || params.labels.only;
        let labels_changed = match (&self.label_key, wants_labels) {
            (None, false) => false,
            (Some(k), true) => k.label_max != volume.label_max.unwrap_or(0) || k.labels != params.labels,
            _ => true,
        };
        let scalar = match &volume.skip {
            VolumeSkip::Scalar { ranges, encoding } => Some((ranges, encoding)),
            VolumeSkip::Rgba { .. } => None,
        };
        let mut replaced = false;
        // Compared in place: this runs every frame, and the TF is cloned only
        // when it changed.
        let range = scalar.map(|_| params.transfer.effective_range(volume.data_range.expect("a scalar volume has a data range")));
        let tf_changed = range.is_some_and(|r| {
            let range_bits = r.map(f32::to_bits);
            self.key.as_ref().is_none_or(|k| k.range != range_bits || k.transfer != params.transfer)
        });
        if tf_changed || labels_changed {
            if tf_changed {
                let range = range.expect("a scalar volume's TF changed");
                self.key = Some(TransferKey { transfer: params.transfer.clone(), range: range.map(f32::to_bits) });
                self.generation += 1;
            }
            self.label_key = wants_labels.then(|| LabelKey { labels: params.labels.clone(), label_max: volume.label_max.unwrap_or(0) });
            let label_table = self.label_key.as_ref().map(|k| LabelTable::new(&k.labels, k.label_max));
            let transfer = self.key.as_ref().map(|k| &k.transfer);
            let (texels, rows) = classification_table(transfer, label_table.as_ref(), gpu_data::TF_TABLE_SIZE);
            if let (true, Some((ranges, encoding)), Some(range)) = (tf_changed, scalar, range) {
                // Row 0 is the TF table the shader reads: its alpha decides the occupancy.
                let alpha: Vec<f32> = texels[..gpu_data::TF_TABLE_SIZE as usize].iter().map(|t| t[3]).collect();
                self.occupancy = Some(ranges.occupancy(&TfLookup { alpha: &alpha, range, storage_step: encoding.storage_step() }));
                self.shadow_grids = vec![None; ranges.reach.len()];
            }
            self.view = create_table(device, queue, &texels, rows);
            // Cells whose labels are all hidden are empty: the primary rays skip them.
            self.cut_occupancy = match (&self.occupancy, &label_table, &volume.label_cells) {
                (Some(tf), Some(table), Some(cells)) => {
                    let mut occupancy = tf.clone();
                    for (occupied, visible) in occupancy.macrocells.iter_mut().zip(cells.visible(table)) {
                        *occupied &= visible;
                    }
                    Some(occupancy)
                }
                _ => None,
            };
            self.macrocell_grids = Default::default();
            if labels_changed {
                // The light volume's shadow samples read the label factors.
                self.generation += 1;
            }
            replaced = true;
        }
        if let Some((ranges, _)) = scalar {
            let index = cell_index(cell);
            if self.macrocell_grids[index].is_none() {
                let occupancy = self.cut_occupancy.as_ref().or(self.occupancy.as_ref()).expect("built above");
                let (dims, words) = occupancy.macrocell_words(ranges, CELL_SIZES[index]);
                self.macrocell_grids[index] = Some(upload_words(device, queue, dims, CELL_SIZES[index], &words));
                replaced = true;
            }
        }
        if replaced {
            self.build_ms = start.elapsed().as_secs_f64() * 1e3;
        }
        replaced
    }

    /// The light-reach occupancy of mip `level` for this TF (made on first use).
    fn shadow_grid(&mut self, volume: &VolumeTexture, level: usize) -> &ReachOccupancy {
        let VolumeSkip::Scalar { ranges, .. } = &volume.skip else { unreachable!("only scalar volumes' grids follow a TF") };
        let occupancy = self.occupancy.as_ref().expect("TransferState::update first");
        self.shadow_grids[level].get_or_insert_with(|| occupancy.shadow(ranges, level))
    }
}

/// One view's uniforms, light volume and bindings (a compare layout has one per view).
pub struct RaymarchBindings {
    uniform_buffer: wgpu::Buffer,
    transfer: TransferState,
    light: LightVolume,
    light_built: Option<LightKey>,
    reach: ReachTexture,
    reach_built: Option<ReachKey>,
    /// CPU time of the last light-reach build.
    pub reach_build_ms: Option<f64>,
    /// Made by the first [`Self::prepare`], remade when what it binds changes.
    bind_group: Option<wgpu::BindGroup>,
    /// The macrocell size `bind_group` was made with.
    bound_cell: u32,
    /// The isosurface's macrocell grids and the iso value they are for
    /// (faithful and fast iso bind them instead of the volume's).
    iso: Option<(u32, Vec<MacrocellTexture>)>,
    /// Whether `bind_group` binds the iso grids.
    bound_iso: bool,
    /// A split stage 5's two composites (made on first use, per target size).
    accumulation: std::sync::Mutex<Option<Accumulation>>,
    /// Whether the volume is scalar (which pipeline variants draw it).
    transfer_scalar: bool,
    /// Whether the volume has a label volume (SPEC §8).
    has_labels: bool,
    /// SPEC §8: the gradient-opacity volume (`cs_gradient_volume`), made when
    /// a frame first asks for gradient opacity; a 1^3 placeholder until then.
    gradient: wgpu::TextureView,
    gradient_built: bool,
}

/// Two RGBA32F images a split stage 5 ping-pongs between: pass k reads one
/// (`reads[j]` binds `views[j]`) and writes the other.
struct Accumulation {
    size: [u32; 2],
    views: [wgpu::TextureView; 2],
    reads: [wgpu::BindGroup; 2],
}

impl Accumulation {
    fn new(device: &wgpu::Device, pipeline: &RaymarchPipeline, size: [u32; 2]) -> Self {
        let make = |k: usize| {
            let texture = device.create_texture(&wgpu::TextureDescriptor {
                label: Some(["raymarch accumulation 0", "raymarch accumulation 1"][k]),
                size: wgpu::Extent3d { width: size[0], height: size[1], depth_or_array_layers: 1 },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: ACCUMULATION_FORMAT,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            });
            texture.create_view(&Default::default())
        };
        let views = [make(0), make(1)];
        let read = |k: usize| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("raymarch accumulation"),
                layout: &pipeline.accumulation_layout,
                entries: &[wgpu::BindGroupEntry { binding: slots::PREVIOUS, resource: wgpu::BindingResource::TextureView(&views[k]) }],
            })
        };
        let reads = [read(0), read(1)];
        Self { size, views, reads }
    }
}

impl RaymarchBindings {
    /// A view's bindings of `volume`; the first [`Self::prepare`] builds the
    /// TF state and the bind group.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, volume: &VolumeTexture) -> Self {
        let uniform_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("raymarch uniforms"),
            size: std::mem::size_of::<RaymarchUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        // A 1^3 placeholder until the fast mode asks for a light volume.
        let light = create_light_volume(device, 1);
        // Likewise for the light reach until stage 5 asks for it.
        let reach = create_reach_texture(device, [1, 1, 1]);
        let transfer = TransferState::placeholder(device, queue);
        Self {
            uniform_buffer,
            transfer,
            light,
            light_built: None,
            reach,
            reach_built: None,
            reach_build_ms: None,
            bind_group: None,
            bound_cell: 0,
            iso: None,
            bound_iso: false,
            accumulation: Default::default(),
            transfer_scalar: volume.data_range.is_some(),
            has_labels: volume.label_max.is_some(),
            gradient: create_gradient_volume(device, [1, 1, 1]).1,
            gradient_built: false,
        }
    }

    /// The macrocell grid of `cell` voxels (the volume's, or for a scalar
    /// volume this view's TF's).
    fn macrocells<'a>(volume: &'a VolumeTexture, transfer: &'a TransferState, cell: u32) -> &'a MacrocellTexture {
        match &volume.skip {
            VolumeSkip::Rgba { macrocell_grids, .. } => &macrocell_grids[cell_index(cell)],
            VolumeSkip::Scalar { .. } => transfer.macrocell_grids[cell_index(cell)].as_ref().expect("TransferState::update made it"),
        }
    }

    /// The light-reach occupancy of shadow mip `level`.
    fn shadow_grid<'a>(volume: &'a VolumeTexture, transfer: &'a mut TransferState, level: usize) -> &'a ReachOccupancy {
        match &volume.skip {
            VolumeSkip::Rgba { shadow_grids, .. } => &shadow_grids[level],
            VolumeSkip::Scalar { .. } => transfer.shadow_grid(volume, level),
        }
    }

    /// CPU time of the last TF rebuild (table and grids; scalar volumes).
    pub fn transfer_build_ms(&self) -> Option<f64> {
        self.transfer.key.as_ref().map(|_| self.transfer.build_ms)
    }

    #[allow(clippy::too_many_arguments)]
    fn make_bind_group(
        device: &wgpu::Device,
        pipeline: &RaymarchPipeline,
        volume: &VolumeTexture,
        uniforms: &wgpu::Buffer,
        light: &LightVolume,
        reach: &ReachTexture,
        transfer: &TransferState,
        iso_grids: Option<&[MacrocellTexture]>,
        cell: u32,
        gradient: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        let macrocells = match iso_grids {
            Some(grids) => &grids[cell_index(cell)],
            None => Self::macrocells(volume, transfer, cell),
        };
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("raymarch"),
            layout: &pipeline.bind_group_layout,
            entries: &[
                wgpu::BindGroupEntry { binding: slots::UNIFORMS, resource: uniforms.as_entire_binding() },
                wgpu::BindGroupEntry { binding: slots::VOLUME_TEXTURE, resource: wgpu::BindingResource::TextureView(&volume.view) },
                wgpu::BindGroupEntry { binding: slots::VOLUME_SAMPLER, resource: wgpu::BindingResource::Sampler(&volume.sampler) },
                wgpu::BindGroupEntry { binding: slots::MACROCELLS, resource: wgpu::BindingResource::TextureView(&macrocells.view) },
                wgpu::BindGroupEntry { binding: slots::LIGHT_VOLUME, resource: wgpu::BindingResource::TextureView(&light.view) },
                wgpu::BindGroupEntry { binding: slots::VOLUME_LEVEL0, resource: wgpu::BindingResource::TextureView(&volume.level0_view) },
                wgpu::BindGroupEntry { binding: slots::LIGHT_REACH, resource: wgpu::BindingResource::TextureView(&reach.view) },
                wgpu::BindGroupEntry { binding: slots::TF_TABLE, resource: wgpu::BindingResource::TextureView(&transfer.view) },
                wgpu::BindGroupEntry {
                    binding: slots::F_RANGES,
                    resource: wgpu::BindingResource::TextureView(&volume.f_range_grids[cell_index(cell)]),
                },
                wgpu::BindGroupEntry { binding: slots::LABELS, resource: wgpu::BindingResource::TextureView(&volume.labels_view) },
                wgpu::BindGroupEntry { binding: slots::GRADIENT_VOLUME, resource: wgpu::BindingResource::TextureView(gradient) },
            ],
        })
    }

    /// Rebuilds the light reach (CPU) and uploads it when the light or the
    /// shadow mip changed; returns whether the texture was replaced.
    fn update_reach(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, volume: &VolumeTexture, uniforms: &RaymarchUniforms) -> bool {
        let key = ReachKey {
            transfer: self.transfer.generation,
            light_dir: uniforms.light_dir.to_array().map(f32::to_bits),
            shadow_mip: uniforms.shadow_mip.to_bits(),
        };
        if self.reach_built == Some(key) {
            return false;
        }
        let start = std::time::Instant::now();
        let reach = LightReach::build(Self::shadow_grid(volume, &mut self.transfer, uniforms.shadow_mip as usize), uniforms.light_dir);
        let replaced = self.reach.dims != reach.dims;
        if replaced {
            self.reach = create_reach_texture(device, reach.dims);
        }
        let [w, h, d] = reach.dims;
        queue.write_texture(
            self.reach.texture.as_image_copy(),
            bytemuck::cast_slice(&reach.reach),
            wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(4 * w), rows_per_image: Some(h) },
            wgpu::Extent3d { width: w, height: h, depth_or_array_layers: d },
        );
        self.reach_built = Some(key);
        self.reach_build_ms = Some(start.elapsed().as_secs_f64() * 1e3);
        replaced
    }

    /// Writes the uniforms and brings the bindings, the TF (table and, for a
    /// scalar volume, its skipping grids) and (in fast mode, stage 5) the
    /// light volume up to date, recording its compute pass into `encoder`.
    /// `uniforms` are those of `params` ([`RaymarchUniforms::new`]).
    /// Returns whether the light volume was rebuilt.
    #[allow(clippy::too_many_arguments)]
    pub fn prepare(
        &mut self,
        (device, queue): (&wgpu::Device, &wgpu::Queue),
        encoder: &mut wgpu::CommandEncoder,
        pipeline: &RaymarchPipeline,
        volume: &VolumeTexture,
        params: &RenderParams,
        uniforms: &RaymarchUniforms,
        light_timestamps: Option<wgpu::ComputePassTimestampWrites<'_>>,
    ) -> bool {
        queue.write_buffer(&self.uniform_buffer, 0, bytemuck::bytes_of(uniforms));
        let shadows = params.stage == Stage::Shadows;
        let wants_light = params.mode == Mode::Fast && shadows;
        let cell = uniforms.cell_size as u32;
        let mut rebind = cell != self.bound_cell || self.bind_group.is_none();
        rebind |= self.transfer.update(device, queue, volume, params, cell);
        let wants_iso = params.stage == Stage::Iso && params.mode != Mode::Naive;
        if wants_iso {
            let iso = params.effective_iso_value(volume.data_range);
            if self.iso.as_ref().is_none_or(|(bits, _)| *bits != iso.to_bits()) {
                self.iso = Some((iso.to_bits(), upload_grids(device, queue, &volume.iso_grids(iso))));
                rebind = true;
            }
        }
        rebind |= wants_iso != self.bound_iso;
        // Slabs read gradient opacity's differences from the slab itself.
        let wants_gradient = volume.data_range.is_some() && params.transfer.gradient_opacity.is_some() && volume.slabs.is_none();
        if wants_gradient && !self.gradient_built {
            self.build_gradient(device, encoder, pipeline, volume);
            rebind = true;
        }
        let wants_reach = params.mode != Mode::Naive && shadows;
        if wants_reach {
            rebind |= self.update_reach(device, queue, volume, uniforms);
        }
        if wants_light && self.light.size != params.accel.light_volume_size {
            self.light = create_light_volume(device, params.accel.light_volume_size);
            self.light_built = None;
            rebind = true;
        }
        if rebind {
            let iso_grids = self.iso.as_ref().filter(|_| wants_iso).map(|(_, grids)| grids.as_slice());
            let bind_group = Self::make_bind_group(
                device,
                pipeline,
                volume,
                &self.uniform_buffer,
                &self.light,
                &self.reach,
                &self.transfer,
                iso_grids,
                cell,
                &self.gradient,
            );
            self.bind_group = Some(bind_group);
            self.bound_cell = cell;
            self.bound_iso = wants_iso;
        }
        let key = LightKey::of(params, uniforms, self.transfer.generation);
        if !wants_light || self.light_built == Some(key) {
            return false;
        }
        let light_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("light volume"),
            layout: &pipeline.light_bind_group_layout,
            entries: &[
                wgpu::BindGroupEntry { binding: slots::UNIFORMS, resource: self.uniform_buffer.as_entire_binding() },
                wgpu::BindGroupEntry { binding: slots::VOLUME_TEXTURE, resource: wgpu::BindingResource::TextureView(&volume.view) },
                wgpu::BindGroupEntry { binding: slots::VOLUME_SAMPLER, resource: wgpu::BindingResource::Sampler(&volume.sampler) },
                wgpu::BindGroupEntry { binding: slots::LIGHT_VOLUME_OUT, resource: wgpu::BindingResource::TextureView(&self.light.view) },
                wgpu::BindGroupEntry { binding: slots::LIGHT_REACH, resource: wgpu::BindingResource::TextureView(&self.reach.view) },
                wgpu::BindGroupEntry { binding: slots::TF_TABLE, resource: wgpu::BindingResource::TextureView(&self.transfer.view) },
                wgpu::BindGroupEntry { binding: slots::LABELS, resource: wgpu::BindingResource::TextureView(&volume.labels_view) },
            ],
        });
        {
            let mut pass = encoder
                .begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("light volume"), timestamp_writes: light_timestamps });
            pass.set_pipeline(pipeline.light_pipeline(device, volume.data_range.is_some(), volume.slabs.is_some()));
            pass.set_bind_group(slots::GROUP_MAIN, &light_bind_group, &[]);
            let size = self.light.size;
            pass.dispatch_workgroups(size.div_ceil(LIGHT_WORKGROUP[0]), size.div_ceil(LIGHT_WORKGROUP[1]), size);
        }
        self.light_built = Some(key);
        true
    }

    /// Fills the gradient-opacity volume of `volume` (SPEC §8) on the GPU.
    fn build_gradient(
        &mut self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        pipeline: &RaymarchPipeline,
        volume: &VolumeTexture,
    ) {
        // One texel of apron on every side (cs_gradient_volume).
        let dims = volume.dims.map(|n| n + 2);
        let (_texture, view) = create_gradient_volume(device, dims);
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("gradient volume"),
            layout: &pipeline.gradient_bind_group_layout,
            entries: &[
                wgpu::BindGroupEntry { binding: slots::VOLUME_LEVEL0, resource: wgpu::BindingResource::TextureView(&volume.level0_view) },
                wgpu::BindGroupEntry { binding: slots::GRADIENT_OUT, resource: wgpu::BindingResource::TextureView(&view) },
            ],
        });
        {
            let mut pass =
                encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("gradient volume"), timestamp_writes: None });
            pass.set_pipeline(&pipeline.gradient_pipeline);
            pass.set_bind_group(slots::GROUP_MAIN, &bind_group, &[]);
            let [w, h, d] = dims;
            pass.dispatch_workgroups(w.div_ceil(LIGHT_WORKGROUP[0]), h.div_ceil(LIGHT_WORKGROUP[1]), d);
        }
        self.gradient = view;
        self.gradient_built = true;
    }

    fn bind_group(&self) -> &wgpu::BindGroup {
        self.bind_group.as_ref().expect("RaymarchBindings::prepare before drawing")
    }

    /// Forgets the light reach, so the next `prepare` of stage 5 rebuilds it (benchmarks).
    pub fn invalidate_light_reach(&mut self) {
        self.reach_built = None;
    }

    /// Forgets the light volume, so the next `prepare` rebuilds it (benchmarks).
    pub fn invalidate_light_volume(&mut self) {
        self.light_built = None;
    }

    /// Records the raymarch of `params` as its own render pass into `target`
    /// of `size` pixels (optionally timed): the one pass the CLI, the views
    /// and exports share. A stage 5 past the loop budget
    /// ([`crate::render::segments`]) records its passes and the resolve
    /// instead, timed from the first pass's start to the resolve's end.
    #[allow(clippy::too_many_arguments)]
    pub fn record_pass(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        pipeline: &RaymarchPipeline,
        params: &RenderParams,
        target: &wgpu::TextureView,
        size: [u32; 2],
        timestamp_writes: Option<wgpu::RenderPassTimestampWrites<'_>>,
    ) {
        let Some(plan) = SegmentPlan::of(params) else {
            // A frame in one pass frees the split's images (2 x 16 bytes a pixel).
            self.accumulation.lock().unwrap_or_else(|p| p.into_inner()).take();
            let mut pass = begin_pass(encoder, "raymarch", target, timestamp_writes);
            self.draw(device, &mut pass, pipeline, params);
            return;
        };
        let accumulation = self.accumulation_of(device, pipeline, size);
        let accumulation = accumulation.as_ref().expect("made by accumulation_of");
        let (mut first_writes, last_writes) = match timestamp_writes {
            Some(w) => (
                Some(wgpu::RenderPassTimestampWrites {
                    query_set: w.query_set,
                    beginning_of_pass_write_index: w.beginning_of_pass_write_index,
                    end_of_pass_write_index: None,
                }),
                Some(wgpu::RenderPassTimestampWrites {
                    query_set: w.query_set,
                    beginning_of_pass_write_index: None,
                    end_of_pass_write_index: w.end_of_pass_write_index,
                }),
            ),
            None => (None, None),
        };
        let segment_pipeline = pipeline.variant(device, &VariantKey::of(params, self.transfer_scalar, self.has_labels));
        // Pass k writes image k % 2 and reads the other (pass 0 reads nothing).
        for k in 0..plan.passes {
            self.record_continuing_draw(encoder, &segment_pipeline, accumulation, (k, k), first_writes.take());
        }
        let last = ((plan.passes - 1) % 2) as usize;
        self.record_resolve(device, encoder, pipeline, params.stage, target, &accumulation.reads[last], last_writes);
    }

    /// Records the last step of a multi-pass frame: the image `last` binds over the background into `target`.
    #[allow(clippy::too_many_arguments)]
    fn record_resolve(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        pipeline: &RaymarchPipeline,
        stage: Stage,
        target: &wgpu::TextureView,
        last: &wgpu::BindGroup,
        timestamp_writes: Option<wgpu::RenderPassTimestampWrites<'_>>,
    ) {
        let mut pass = begin_pass(encoder, "raymarch resolve", target, timestamp_writes);
        pass.set_pipeline(pipeline.resolve(device, stage));
        pass.set_bind_group(slots::GROUP_MAIN, self.bind_group(), &[]);
        pass.set_bind_group(slots::GROUP_ACCUMULATION, last, &[]);
        pass.draw(0..3, 0..1);
    }

    /// Rewrites the uniforms (the slab fields of each pass of an out-of-core frame).
    pub fn write_uniforms(&self, queue: &wgpu::Queue, uniforms: &RaymarchUniforms) {
        queue.write_buffer(&self.uniform_buffer, 0, bytemuck::bytes_of(uniforms));
    }

    /// Records one slab's passes of an out-of-core frame ([`super::slabs`]):
    /// one draw per pass of a split stage 5 (one without a split), each
    /// continuing the image the draw before wrote; `draws` counts the
    /// frame's draws so far (the images alternate).
    pub fn record_slab_draws(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        pipeline: &RaymarchPipeline,
        params: &RenderParams,
        size: [u32; 2],
        draws: &mut u32,
    ) {
        let accumulation = self.accumulation_of(device, pipeline, size);
        let accumulation = accumulation.as_ref().expect("made by accumulation_of");
        let segments = SegmentPlan::of(params).map_or(1, |plan| plan.passes);
        let slab_pipeline = pipeline.variant(device, &VariantKey::of(params, self.transfer_scalar, self.has_labels).in_slabs());
        for segment in 0..segments {
            self.record_continuing_draw(encoder, &slab_pipeline, accumulation, (*draws, segment), None);
            *draws += 1;
        }
    }

    /// Records draw `index` of a multi-pass frame (split stage 5 or slabs)
    /// with `pipeline`'s instance `instance`: it writes image `index % 2`
    /// and reads the other, which the draw before wrote.
    fn record_continuing_draw(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        pipeline: &wgpu::RenderPipeline,
        accumulation: &Accumulation,
        (index, instance): (u32, u32),
        timestamp_writes: Option<wgpu::RenderPassTimestampWrites<'_>>,
    ) {
        let write = (index % 2) as usize;
        let mut pass = begin_pass(encoder, "raymarch pass", &accumulation.views[write], timestamp_writes);
        pass.set_pipeline(pipeline);
        pass.set_bind_group(slots::GROUP_MAIN, self.bind_group(), &[]);
        pass.set_bind_group(slots::GROUP_ACCUMULATION, &accumulation.reads[1 - write], &[]);
        pass.draw(0..3, instance..instance + 1);
    }

    /// Records the end of an out-of-core frame of `draws` draws: the last
    /// image over the background into `target`.
    #[allow(clippy::too_many_arguments)]
    pub fn record_slab_resolve(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        pipeline: &RaymarchPipeline,
        params: &RenderParams,
        target: &wgpu::TextureView,
        size: [u32; 2],
        draws: u32,
    ) {
        let accumulation = self.accumulation_of(device, pipeline, size);
        let accumulation = accumulation.as_ref().expect("made by accumulation_of");
        let last = ((draws.max(1) - 1) % 2) as usize;
        self.record_resolve(device, encoder, pipeline, params.stage, target, &accumulation.reads[last], None);
    }

    /// The two images of a multi-pass frame, made for `size` when they are not.
    fn accumulation_of(
        &self,
        device: &wgpu::Device,
        pipeline: &RaymarchPipeline,
        size: [u32; 2],
    ) -> std::sync::MutexGuard<'_, Option<Accumulation>> {
        let mut accumulation = self.accumulation.lock().unwrap_or_else(|p| p.into_inner());
        if accumulation.as_ref().is_none_or(|a| a.size != size) {
            *accumulation = Some(Accumulation::new(device, pipeline, size));
        }
        accumulation
    }

    /// Records the full-screen draw of `params`' stage and mode into an open pass.
    pub fn draw(&self, device: &wgpu::Device, pass: &mut wgpu::RenderPass<'_>, pipeline: &RaymarchPipeline, params: &RenderParams) {
        pass.set_pipeline(&pipeline.variant(device, &VariantKey::of(params, self.transfer_scalar, self.has_labels)));
        pass.set_bind_group(slots::GROUP_MAIN, self.bind_group(), &[]);
        pass.draw(0..3, 0..1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::registry::{Kind, PARAMS, Value};

    /// A value of `row` next to its default (large step counts would also
    /// split stage 5 into passes, another variant).
    fn neighbour(kind: Kind) -> Value {
        match kind {
            Kind::Int { default, max, one_of, .. } => {
                Value::Int(one_of.iter().copied().find(|&v| v != default).unwrap_or(if default < max { default + 1 } else { default - 1 }))
            }
            Kind::Float { default, .. } => Value::Float(default * 0.5),
            Kind::Bool { default, .. } => Value::Bool(!default),
            Kind::Choice { default, names, .. } => Value::Choice((default + 1) % names.len()),
            Kind::Custom { .. } => unreachable!(),
        }
    }

    #[test]
    fn registry_pipeline_switches_are_what_selects_a_variant() {
        for row in PARAMS.iter().filter(|r| r.is_generic()) {
            let mut selects = false;
            for stage in Stage::ALL {
                for mode in Mode::ALL {
                    for scalar in [false, true] {
                        let base = RenderParams { stage, mode, ..RenderParams::default() };
                        let mut changed = base.clone();
                        row.set(&mut changed, neighbour(row.kind));
                        selects |= VariantKey::of(&base, scalar, false) != VariantKey::of(&changed, scalar, false);
                    }
                }
            }
            assert_eq!(selects, row.pipeline_switch(), "{}: its row's shader says {:?}", row.key, row.shader);
        }
    }
}
