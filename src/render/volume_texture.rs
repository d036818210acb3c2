//! The volume as a 3D `Rgba8Unorm` texture with the CPU-built mip chain of
//! SPEC §1, and its sampler (linear within a level, nearest between levels).

use super::RenderError;
use crate::volume::Volume;
use crate::volume::light_reach::ReachOccupancy;
use crate::volume::macrocells::{CELL_SIZES, MacrocellGrid};
use crate::volume::skip_grids::SkipGrids;
use crate::volume::mips::MipChain;

/// One macrocell grid on the GPU (`R32Uint`, read with `textureLoad`): each
/// cell's distance to the nearest occupied cell
/// ([`MacrocellGrid::empty_distance`]), 0 where occupied, and an occupied
/// cell's sub-box ([`MacrocellGrid::gpu_cells`]).
pub struct MacrocellTexture {
    pub view: wgpu::TextureView,
    pub dims: [u32; 3],
    pub cell: u32,
}

pub struct VolumeTexture {
    pub texture: wgpu::Texture,
    pub view: wgpu::TextureView,
    /// Level 0 only, for primary samples.
    pub level0_view: wgpu::TextureView,
    pub sampler: wgpu::Sampler,
    pub dims: [u32; 3],
    pub level_count: u32,
    /// Half extents of the world box (SPEC §1).
    pub half_extent: glam::Vec3,
    /// Where the volume came from, for messages.
    pub source: String,
    /// Macrocell grids of level 0, one per size in [`CELL_SIZES`].
    pub macrocell_grids: Vec<MacrocellTexture>,
    /// Occupancy of every level for the shadow rays' reach
    /// ([`crate::volume::light_reach`]), level 0 first.
    pub shadow_grids: Vec<ReachOccupancy>,
    /// CPU time spent building the macrocell grids (both kinds).
    pub macrocell_build_ms: f64,
}

impl VolumeTexture {
    /// Uploads `volume`, all levels of `mips` and its skipping `grids` (built
    /// with [`SkipGrids::build`]); refuses a volume larger than the device's
    /// `max_texture_dimension_3d`.
    pub fn upload(device: &wgpu::Device, queue: &wgpu::Queue, volume: &Volume, mips: &MipChain, grids: SkipGrids) -> Result<Self, RenderError> {
        let max = device.limits().max_texture_dimension_3d;
        if volume.dims.iter().any(|&d| d > max) {
            return Err(RenderError::VolumeTooLarge { volume: volume.source.clone(), dims: volume.dims, max });
        }
        let level_count = mips.level_count();
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("volume"),
            size: wgpu::Extent3d {
                width: volume.dims[0],
                height: volume.dims[1],
                depth_or_array_layers: volume.dims[2],
            },
            mip_level_count: level_count,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D3,
            format: wgpu::TextureFormat::Rgba8Unorm,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        for k in 0..level_count {
            let level = mips.level(volume, k);
            let [w, h, d] = level.dims;
            queue.write_texture(
                wgpu::TexelCopyTextureInfo {
                    texture: &texture,
                    mip_level: k,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                bytemuck::cast_slice(level.voxels),
                wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(4 * w), rows_per_image: Some(h) },
                wgpu::Extent3d { width: w, height: h, depth_or_array_layers: d },
            );
        }
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        let level0_view = texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some("volume level 0"),
            base_mip_level: 0,
            mip_level_count: Some(1),
            ..Default::default()
        });
        let macrocell_grids = grids.macrocells.iter().map(|g| upload_grid(device, queue, g)).collect();
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("volume"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            address_mode_w: wgpu::AddressMode::ClampToEdge,
            // The course's LINEAR_MIPMAP_NEAREST / LINEAR, with min and mag in
            // their right places; explicit-level reads ignore both.
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Nearest,
            ..Default::default()
        });
        Ok(Self {
            texture,
            view,
            level0_view,
            sampler,
            dims: volume.dims,
            level_count,
            half_extent: volume.box_half_extent(),
            source: volume.source.clone(),
            macrocell_grids,
            shadow_grids: grids.shadow,
            macrocell_build_ms: grids.build_ms,
        })
    }

    /// The grid with `cell` voxels per edge (the nearest supported size).
    pub fn macrocells(&self, cell: u32) -> &MacrocellTexture {
        let index = CELL_SIZES.iter().position(|&c| c >= cell).unwrap_or(CELL_SIZES.len() - 1);
        &self.macrocell_grids[index]
    }
}

fn upload_grid(device: &wgpu::Device, queue: &wgpu::Queue, grid: &MacrocellGrid) -> MacrocellTexture {
    let [w, h, d] = grid.dims;
    let size = wgpu::Extent3d { width: w, height: h, depth_or_array_layers: d };
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("macrocells"),
        size,
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D3,
        format: wgpu::TextureFormat::R32Uint,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    queue.write_texture(
        texture.as_image_copy(),
        bytemuck::cast_slice(&grid.gpu_cells()),
        wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(4 * w), rows_per_image: Some(h) },
        size,
    );
    MacrocellTexture { view: texture.create_view(&Default::default()), dims: grid.dims, cell: grid.cell }
}
