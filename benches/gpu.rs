//! What a TF edit costs from the edit to the new image (issue target: one
//! frame plus 5 ms), on the offscreen renderer the workbench's view shares
//! its pipeline with: `frame_same_tf` renders `builtin:phantom256` (stage 4,
//! faithful, 512x512) again with the same TF, `frame_after_tf_edit` with a
//! TF that changed since the last frame (the table, the occupancy and the
//! grid words rebuilt and uploaded first). Their difference is the edit's
//! cost. `cargo bench --bench gpu` (lavapipe on a machine without a GPU).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use volwb::params::{RenderParams, Stage, Transfer};
use volwb::render::OffscreenRenderer;
use volwb::volume::load;
use volwb::volume::prepared::PreparedVolume;

fn tf_edit_to_image(c: &mut Criterion) {
    volwb::files::ensure_private_runtime_dir();
    let mut renderer = OffscreenRenderer::new_headless().expect("a wgpu adapter (lavapipe will do)");
    renderer.set_prepared(PreparedVolume::new(load::load("builtin:phantom256").unwrap())).unwrap();
    // The bone TF of the README's scalar tables, and the same with its top moved a little.
    let bone = Transfer { range: Some([1000.0, 2000.0]), opacity: vec![[0.0, 0.0], [0.5, 0.0], [1.0, 0.9]], ..Transfer::default() };
    let edited = Transfer { opacity: vec![[0.0, 0.0], [0.5, 0.0], [1.0, 0.85]], ..bone.clone() };
    let params =
        |transfer: &Transfer| RenderParams { stage: Stage::Composite, steps: 128, transfer: transfer.clone(), ..RenderParams::default() };
    let (a, b) = (params(&bone), params(&edited));
    let (w, h) = (512, 512);
    renderer.render(&a, w, h).unwrap();
    let mut group = c.benchmark_group("tf_edit");
    group.sample_size(10);
    group.bench_function("frame_same_tf", |bench| bench.iter(|| renderer.render(black_box(&a), w, h).unwrap()));
    let mut flip = false;
    group.bench_function("frame_after_tf_edit", |bench| {
        bench.iter(|| {
            flip = !flip;
            renderer.render(black_box(if flip { &b } else { &a }), w, h).unwrap()
        })
    });
    group.finish();
}

criterion_group!(benches, tf_edit_to_image);
criterion_main!(benches);
