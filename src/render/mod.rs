//! The wgpu renderer: device set-up, the volume texture with its mips, the
//! raymarch pass, an offscreen target with readback, and GPU timing. The same
//! pieces serve the CLI, the benchmarks, the tests and the workbench.

pub mod context;
pub mod fullscreen;
pub mod gpu_data;
pub mod offscreen;
pub mod raymarch;
pub mod readback;
pub mod segments;
pub mod shader_lib;
pub mod slab_texture;
pub mod slabs;
pub mod slots;
pub mod texels;
pub mod timing;
pub mod volume_texture;

pub use context::GpuContext;
pub use offscreen::OffscreenRenderer;
pub use raymarch::RaymarchPipeline;
pub use volume_texture::VolumeTexture;

#[derive(thiserror::Error, Debug)]
pub enum RenderError {
    #[error(
        "no GPU adapter found ({0}); on a machine without a GPU install Mesa's software Vulkan driver: apt-get install -y mesa-vulkan-drivers libvulkan1"
    )]
    NoAdapter(String),
    #[error("could not open the GPU device on {adapter}: {message}")]
    RequestDevice { adapter: String, message: String },
    #[error("{volume}: volume {dims:?} exceeds this adapter's largest 3D texture ({max} per axis)")]
    VolumeTooLarge { volume: String, dims: [u32; 3], max: u32 },
    #[error("{volume}: its texture and mips take {bytes} bytes, more than the GPU could allocate ({why})")]
    OutOfGpuMemory { volume: String, bytes: u64, why: String },
    #[error("{volume}: this GPU lacks {what}")]
    MissingFeature { volume: String, what: String },
    #[error("image size {width}x{height} is not supported: each side must be 1..={max}")]
    BadImageSize { width: u32, height: u32, max: u32 },
    #[error("shader {path}: {message}")]
    Shader { path: String, message: String },
    #[error("GPU error: {0}")]
    Gpu(String),
    #[error(transparent)]
    Readback(#[from] readback::ReadbackError),
    #[error(transparent)]
    Slabs(#[from] slabs::SlabLimit),
    /// A streamed volume's planes could not be read.
    #[error(transparent)]
    Source(#[from] crate::volume::formats::FormatError),
}
