//! The difference view: [`DifferenceCallback`] renders views A and B offscreen
//! in `prepare()` like any view, then `paint()` draws `min(1, |A - B| * gain)`
//! from both images (`shaders/difference.wgsl`). Whenever either image changed,
//! both are copied out and read back without stalling the UI; the PSNR between
//! them is then [`crate::metrics::psnr_rgb`] of exactly those bytes.
//!
//! The difference view is built on the views: this module uses
//! [`ViewResources`], and its own [`DifferenceResources`] sit beside them in
//! egui's callback resources (created on first use), so `view` knows nothing
//! of it.

use egui_wgpu::wgpu;

use crate::metrics::{fitted_gain, psnr_rgb};
use crate::params::RenderParams;

use crate::render::fullscreen::{fragment_texture_entry, image_pipeline};
use crate::render::readback::ImageReadback;

use crate::app::view::{Tiling, ViewResources};

const SHADER: &str = concat!(include_str!("../../../shaders/image_quad.wgsl"), include_str!("../../../shaders/difference.wgsl"));

/// `DifferenceUniforms` in difference.wgsl.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct DifferenceUniforms {
    gain: f32,
    _pad: [f32; 3],
}

const _: () = assert!(std::mem::size_of::<DifferenceUniforms>() == 16);

/// Which images a readback or bind group was made from (`ViewResources::image_id`).
type ImagePair = (u64, u64);

enum Readback {
    Idle,
    /// Copies recorded in a frame's command buffers; mapped once they were submitted.
    Recorded {
        images: ImagePair,
        a: ImageReadback,
        b: ImageReadback,
    },
    Mapping {
        images: ImagePair,
        a: ImageReadback,
        b: ImageReadback,
    },
}

/// The PSNR between A and B and the size of the images it was measured on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PsnrResult {
    pub db: f64,
    pub size: [u32; 2],
    /// The gain that shows this difference well ([`crate::metrics::fitted_gain`]).
    pub fitted_gain: f32,
    /// Whether it was measured on the images now shown.
    pub current: bool,
}

pub struct DifferenceResources {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    uniforms: wgpu::Buffer,
    /// Bind group of the two view textures (`ViewResources::texture_id` of each).
    bind_group: Option<(ImagePair, wgpu::BindGroup)>,
    readback: Readback,
    /// The last PSNR and the images it belongs to.
    measured: Option<(ImagePair, f64, [u32; 2], f32)>,
    /// The images drawn last.
    shown: Option<ImagePair>,
}

impl DifferenceResources {
    pub fn new(device: &wgpu::Device, target_format: wgpu::TextureFormat) -> Self {
        let entries = [
            fragment_texture_entry(0),
            fragment_texture_entry(1),
            wgpu::BindGroupLayoutEntry {
                binding: 2,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: wgpu::BufferSize::new(std::mem::size_of::<DifferenceUniforms>() as u64),
                },
                count: None,
            },
        ];
        let (layout, pipeline) = image_pipeline(device, "difference", SHADER, &entries, target_format);
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("difference uniforms"),
            size: std::mem::size_of::<DifferenceUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self { pipeline, layout, uniforms, bind_group: None, readback: Readback::Idle, measured: None, shown: None }
    }

    /// Moves readbacks along: maps submitted copies, and computes the PSNR
    /// once both are mapped. Call between frames (never between a frame's
    /// `prepare` and its submission).
    pub fn poll(&mut self, device: &wgpu::Device) {
        match std::mem::replace(&mut self.readback, Readback::Idle) {
            Readback::Idle => {}
            Readback::Recorded { images, mut a, mut b } => {
                a.request_map();
                b.request_map();
                let _ = device.poll(wgpu::PollType::Poll);
                self.readback = Readback::Mapping { images, a, b };
                self.poll(device);
            }
            Readback::Mapping { images, a, b } => {
                let _ = device.poll(wgpu::PollType::Poll);
                match (a.try_read(), b.try_read()) {
                    (Some(Ok(ia)), Some(Ok(ib))) => {
                        let size = [ia.width(), ia.height()];
                        self.measured = Some((images, psnr_rgb(&ia, &ib), size, fitted_gain(&ia, &ib)));
                    }
                    (Some(Err(e)), _) | (_, Some(Err(e))) => eprintln!("volwb: difference view readback: {e}"),
                    _ => self.readback = Readback::Mapping { images, a, b },
                }
            }
        }
    }

    /// A readback is on its way (the app keeps repainting until it lands).
    pub fn pending(&self) -> bool {
        !matches!(self.readback, Readback::Idle) || self.shown.is_some_and(|s| self.measured.is_none_or(|(m, ..)| m != s))
    }

    pub fn psnr(&self) -> Option<PsnrResult> {
        let (images, db, size, fitted_gain) = self.measured?;
        Some(PsnrResult { db, size, current: self.shown == Some(images), fitted_gain })
    }
}

/// The two images a difference is drawn from, taken from the views.
struct Images {
    /// `ViewResources::target_ids` of A and B: (texture ids, image ids).
    textures: ImagePair,
    images: ImagePair,
    views: (wgpu::TextureView, wgpu::TextureView),
    textures_gpu: (wgpu::Texture, wgpu::Texture),
}

impl Images {
    fn of(resources: &ViewResources, a: usize, b: usize) -> Option<Self> {
        let (ta, tb) = (resources.target_ids(a)?, resources.target_ids(b)?);
        Some(Self {
            textures: (ta.0, tb.0),
            images: (ta.1, tb.1),
            views: (resources.image_view(a)?.clone(), resources.image_view(b)?.clone()),
            textures_gpu: (resources.image_texture(a)?.clone(), resources.image_texture(b)?.clone()),
        })
    }
}

impl DifferenceResources {
    /// Writes the gain, binds the two images and, when they changed since the
    /// last measurement, records their copies for the PSNR.
    fn prepare_difference(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, inputs: Images, gain: f32) -> Option<wgpu::CommandBuffer> {
        let Images { textures, images, views: (view_a, view_b), textures_gpu: (tex_a, tex_b) } = inputs;
        queue.write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&DifferenceUniforms { gain, _pad: [0.0; 3] }));
        if self.bind_group.as_ref().is_none_or(|(ids, _)| *ids != textures) {
            let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("difference"),
                layout: &self.layout,
                entries: &[
                    wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(&view_a) },
                    wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(&view_b) },
                    wgpu::BindGroupEntry { binding: 2, resource: self.uniforms.as_entire_binding() },
                ],
            });
            self.bind_group = Some((textures, bind_group));
        }
        self.shown = Some(images);
        let measured = self.measured.as_ref().is_some_and(|(m, ..)| *m == images);
        if measured || !matches!(self.readback, Readback::Idle) {
            return None;
        }
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("difference readback") });
        let ra = ImageReadback::record(device, &mut encoder, &tex_a);
        let rb = ImageReadback::record(device, &mut encoder, &tex_b);
        self.readback = Readback::Recorded { images, a: ra, b: rb };
        Some(encoder.finish())
    }
}

/// The difference view of views `a` and `b` for one frame.
pub struct DifferenceCallback {
    pub a: usize,
    pub b: usize,
    pub params_a: RenderParams,
    pub params_b: RenderParams,
    pub size: [u32; 2],
    pub gain: f32,
    pub frame: u64,
    pub tiling: Tiling,
}

impl egui_wgpu::CallbackTrait for DifferenceCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen_descriptor: &egui_wgpu::ScreenDescriptor,
        _egui_encoder: &mut wgpu::CommandEncoder,
        callback_resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        let Some(resources) = callback_resources.get_mut::<ViewResources>() else {
            return Vec::new();
        };
        resources.begin_frame(device, queue, self.frame);
        let mut buffers: Vec<_> =
            resources.render_view(device, queue, self.a, &self.params_a, self.size, false, self.tiling).into_iter().collect();
        buffers.extend(resources.render_view(device, queue, self.b, &self.params_b, self.size, false, self.tiling));
        let format = resources.blit_target_format();
        let Some(inputs) = Images::of(resources, self.a, self.b) else { return buffers };
        let diff = callback_resources.entry::<DifferenceResources>().or_insert_with(|| DifferenceResources::new(device, format));
        // The readback recorded in an earlier frame has been submitted by now.
        diff.poll(device);
        buffers.extend(diff.prepare_difference(device, queue, inputs, self.gain));
        buffers
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        render_pass: &mut wgpu::RenderPass<'static>,
        callback_resources: &egui_wgpu::CallbackResources,
    ) {
        let Some(resources) = callback_resources.get::<ViewResources>() else { return };
        let Some(diff) = callback_resources.get::<DifferenceResources>() else { return };
        let (Some(ta), Some(tb)) = (resources.target_ids(self.a), resources.target_ids(self.b)) else { return };
        let Some((textures, bind_group)) = &diff.bind_group else { return };
        if *textures != (ta.0, tb.0) {
            return;
        }
        render_pass.set_pipeline(&diff.pipeline);
        render_pass.set_bind_group(0, bind_group, &[]);
        render_pass.draw(0..3, 0..1);
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn shader_validates() {
        crate::render::raymarch::validate_wgsl(super::SHADER, "shaders/difference.wgsl").unwrap();
    }
}
