//! One view's bindings: the uniform buffer, the bind group of the frame and
//! what it binds besides the volume (TF state, light volume, light reach,
//! gradient volume), kept up to date by [`RaymarchBindings::prepare`].

use super::super::gpu_data::RaymarchUniforms;
use super::super::volume_texture::{MacrocellTexture, VolumeSkip, VolumeTexture, cell_index, upload_grids};
use super::accumulation::Accumulation;
use super::pipeline::RaymarchPipeline;
use super::slots;
use super::textures::{
    LIGHT_WORKGROUP, LightKey, LightVolume, ReachKey, ReachTexture, create_blue_noise, create_gradient_volume, create_light_volume,
    create_reach_texture, gradient_placeholder,
};
use super::transfer::TransferState;
use crate::params::{Mode, RenderParams, Stage};
use crate::volume::light_reach::{LightReach, ReachOccupancy};

/// One view's uniforms, light volume and bindings (a compare layout has one per view).
pub struct RaymarchBindings {
    pub(super) uniform_buffer: wgpu::Buffer,
    pub(super) transfer: TransferState,
    pub(super) light: LightVolume,
    pub(super) light_built: Option<LightKey>,
    pub(super) reach: ReachTexture,
    pub(super) reach_built: Option<ReachKey>,
    /// CPU time of the last light-reach build.
    pub reach_build_ms: Option<f64>,
    /// Made by the first [`Self::prepare`], remade when what it binds changes.
    pub(super) bind_group: Option<wgpu::BindGroup>,
    /// The macrocell size `bind_group` was made with.
    pub(super) bound_cell: u32,
    /// The isosurface's macrocell grids and the iso value they are for
    /// (faithful and fast iso bind them instead of the volume's).
    pub(super) iso: Option<(u32, Vec<MacrocellTexture>)>,
    /// Whether `bind_group` binds the iso grids.
    pub(super) bound_iso: bool,
    /// A split stage 5's two composites (made on first use, per target size).
    pub(super) accumulation: std::sync::Mutex<Option<Accumulation>>,
    /// Whether the volume is scalar (which pipeline variants draw it).
    pub(super) transfer_scalar: bool,
    /// Whether the volume has a label volume (SPEC §8).
    pub(super) has_labels: bool,
    /// SPEC §8: the gradient-opacity volume (`cs_gradient_volume`: level 0's
    /// value and half differences per texel, which gradient opacity's primary
    /// samples read instead of level 0), made when a frame first asks for
    /// gradient opacity; a 1^3 placeholder until then.
    pub(super) gradient: wgpu::TextureView,
    pub(super) gradient_built: bool,
    /// SPEC §9 jitter's blue-noise mask, made when a frame first asks for
    /// jitter; a 1x1 placeholder until then.
    pub(super) blue_noise: wgpu::TextureView,
    pub(super) blue_noise_built: bool,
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
            gradient: gradient_placeholder(device),
            gradient_built: false,
            blue_noise: create_blue_noise(device, queue, false),
            blue_noise_built: false,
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
        self.transfer.build_ms()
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
        blue_noise: &wgpu::TextureView,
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
                wgpu::BindGroupEntry { binding: slots::BLUE_NOISE, resource: wgpu::BindingResource::TextureView(blue_noise) },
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
        if params.accel.jitter && !self.blue_noise_built {
            self.blue_noise = create_blue_noise(device, queue, true);
            self.blue_noise_built = true;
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
                &self.blue_noise,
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

    /// Fills the gradient-opacity volume of `volume` (SPEC §8) on the GPU: one
    /// texel per level-0 texel (16 bytes a voxel).
    fn build_gradient(
        &mut self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        pipeline: &RaymarchPipeline,
        volume: &VolumeTexture,
    ) {
        let dims = volume.dims;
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

    pub(super) fn bind_group(&self) -> &wgpu::BindGroup {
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
}
