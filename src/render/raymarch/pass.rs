//! Recording the raymarch: one full-screen draw, or the draws of a
//! multi-pass frame (a split stage 5, out-of-core slabs) ping-ponging
//! between two accumulation images, and the resolve that ends it.

use super::super::fullscreen::begin_pass;
use super::super::gpu_data::RaymarchUniforms;
use super::super::segments::SegmentPlan;
use super::accumulation::Accumulation;
use super::bindings::RaymarchBindings;
use super::pipeline::{RaymarchPipeline, VariantKey};
use super::slots;
use crate::params::{RenderParams, Stage};

impl RaymarchBindings {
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

    /// Records one slab's passes of an out-of-core frame ([`crate::render::slabs`]):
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
