//! The views' GPU times: what each timed pass was, and the profiler's
//! results turned into one time per view frame (a progressive frame's bands
//! summed).

use egui_wgpu::wgpu;
use wgpu_profiler::GpuTimerQueryResult;

use super::ViewResources;
use super::cost::CostClass;

/// What a recorded pass was, so its GPU time can be reported as such.
#[derive(Clone, Copy, Debug)]
pub(super) struct QueryInfo {
    pub(super) view: usize,
    pub(super) preview: bool,
    pub(super) size: [u32; 2],
    /// Samples the frame takes (pixels x steps x shadow samples), for the estimate.
    pub(super) work: f64,
    /// What a sample of it costs like.
    pub(super) class: CostClass,
    /// What its skipping depended on ([`ViewResources::cost_context`]).
    pub(super) context: u64,
    /// For a band: the progressive frame's serial and band count.
    pub(super) band: Option<(u64, u32)>,
    /// Steps per ray of the frame.
    pub(super) steps: u32,
    /// `(k, K)`: frame k (from 1) of an accumulation of K.
    pub(super) frame: Option<(u32, u32)>,
}

/// A GPU time measured for one view's whole frame (one pass, or the sum of
/// a progressive frame's bands).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GpuTime {
    pub view: usize,
    pub ms: f64,
    /// A drag preview (half scale, half steps), not the settings' full quality.
    pub preview: bool,
    /// Image size of the frame.
    pub size: [u32; 2],
    /// Bands it was rendered in (1: one pass).
    pub bands: u32,
    /// Steps per ray it marched.
    pub steps: u32,
    /// `(k, K)`: frame k (from 1) of an accumulation of K frames.
    pub frame: Option<(u32, u32)>,
}

impl ViewResources {
    /// Whether timestamps of a rendered frame are still on their way (the app
    /// keeps repainting until they arrive, so an idle view still shows its time).
    pub fn timing_pending(&self) -> bool {
        self.frame_has_queries || self.pending_profiler_frames > 0
    }

    /// GPU times measured since the last call.
    pub fn take_gpu_times(&mut self) -> Vec<GpuTime> {
        self.gpu_times.drain(..).collect()
    }

    pub(super) fn collect_profiler_results(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, wait: bool) {
        let Some(profiler) = &mut self.profiler else { return };
        let poll = if wait { wgpu::PollType::wait_indefinitely() } else { wgpu::PollType::Poll };
        let _ = device.poll(poll);
        let mut measured = Vec::new();
        while let Some(results) = profiler.process_finished_frame(queue.get_timestamp_period()) {
            self.pending_profiler_frames = self.pending_profiler_frames.saturating_sub(1);
            collect_times(&results, &mut measured);
        }
        for (label, ms) in measured {
            let Some(info) = self.queries.remove(&label) else { continue };
            self.ms_per_work.record(info.class, info.context, ms, info.work);
            let time = |ms, bands| GpuTime {
                view: info.view,
                ms,
                preview: info.preview,
                size: info.size,
                bands,
                steps: info.steps,
                frame: info.frame,
            };
            match info.band {
                None => self.gpu_times.push_back(time(ms, 1)),
                Some((serial, count)) => {
                    let sum = self.band_sums.entry((info.view, serial)).or_insert((0.0, 0));
                    sum.0 += ms;
                    sum.1 += 1;
                    if sum.1 == count {
                        let total = sum.0;
                        self.band_sums.remove(&(info.view, serial));
                        self.gpu_times.push_back(time(total, count));
                    }
                }
            }
        }
        // Bands of a cancelled frame never complete.
        if self.band_sums.len() > 16 {
            self.band_sums.clear();
        }
    }
}

fn collect_times(results: &[GpuTimerQueryResult], out: &mut Vec<(String, f64)>) {
    for result in results {
        if let Some(time) = &result.time {
            out.push((result.label.clone(), (time.end - time.start) * 1e3));
        }
        collect_times(&result.nested_queries, out);
    }
}
