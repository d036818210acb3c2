//! The raymarch pipelines: one per [`VariantKey`] (the shader's pipeline
//! constants), compiled on first use and cached, with the light-volume and
//! gradient-volume compute pipelines and the layouts they share.

use super::super::RenderError;
use super::super::fullscreen::{MAIN_ENTRIES, fullscreen_pipeline};
use super::super::gpu_data;
use super::super::segments::SegmentPlan;
use super::shader::{SHADER_PATH, SHADER_SOURCE, validate_raymarch_wgsl};
use super::slots::{self, Layout};
use crate::params::{Classification, Mode, RenderParams, Skipping, Stage};
use crate::registry;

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
    /// Out-of-core ([`crate::render::slabs`]): a pass over one slab of level 0.
    pub subvolume: bool,
}

/// Where a split stage 5 keeps the composite between passes.
pub(super) const ACCUMULATION_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;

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
        // Pre-integrated segments skip by the TF's occupancy alone
        // (skipping.wgsl's next_segment), which is what their grids hold with
        // labels and gradient opacity too: the cells those leave empty hold
        // for a sample's point but not for the segment around it, so
        // transfer.rs's cut occupancy is for post-classification only.
        let labels = has_labels || params.labels.only;
        let preintegrated = scalar && params.classification == Classification::Preintegrated && Self::classifies_segments(params.stage);
        Self {
            stage: params.stage,
            mode: params.mode,
            skip_range: skips && matches!(accel.skipping, Skipping::Range | Skipping::Both),
            skip_cells: skips && params.stage != Stage::Mip && matches!(accel.skipping, Skipping::Cells | Skipping::Both),
            switches: Self::switches_of(params, scalar),
            segment: SegmentPlan::of(params).is_some(),
            scalar,
            labels,
            gradient_opacity: scalar && params.transfer.gradient_opacity.is_some(),
            preintegrated,
            subvolume: false,
        }
    }

    /// This variant as a pass over one slab ([`crate::render::slabs`]).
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
            ("STAGE".to_owned(), gpu_data::stage_constant(self.stage) as f64),
            ("MODE".to_owned(), gpu_data::mode_constant(self.mode) as f64),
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
        let bind_group_layout = slots::create_layout(device, Layout::Frame);
        let light_bind_group_layout = slots::create_layout(device, Layout::LightVolume);
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("raymarch"),
            bind_group_layouts: &[Some(&bind_group_layout)],
            immediate_size: 0,
        });
        let accumulation_layout = slots::create_layout(device, Layout::Accumulation);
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
        let gradient_bind_group_layout = slots::create_layout(device, Layout::GradientVolume);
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
    pub(super) fn resolve(&self, device: &wgpu::Device, stage: Stage) -> &wgpu::RenderPipeline {
        let (kind, stage) = match stage {
            Stage::Composite | Stage::Shadows => (0, Stage::Shadows),
            Stage::Average => (1, Stage::Average),
            _ => (2, Stage::Mip),
        };
        self.resolve[kind].get_or_init(|| {
            let entries = ["vs_main", "fs_resolve"];
            let constants = [("STAGE", gpu_data::stage_constant(stage) as f64)];
            fullscreen_pipeline(device, "raymarch resolve", &self.module, &self.segment_layout, &constants, self.target_format, entries)
        })
    }

    /// `cs_light_volume` for a volume of this kind, held whole or in slabs.
    pub(super) fn light_pipeline(&self, device: &wgpu::Device, scalar: bool, slabs: bool) -> &wgpu::ComputePipeline {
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
