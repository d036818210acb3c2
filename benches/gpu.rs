//! What a TF edit costs from the edit to the new image (issue target: one
//! frame plus 5 ms), on the offscreen renderer the workbench's view shares
//! its pipeline with: `builtin:phantom256`, stage 4 faithful, 512x512, two TFs
//! A and B (the bone TF and the same with its top lowered) drawn in turn.
//! `two_tfs_no_edit` draws them on two renderers, each keeping its TF;
//! `two_tfs_edited` on one, so every frame follows an edit (the table, the
//! occupancy and the grid words rebuilt and uploaded first). Their
//! difference is the edit's cost. `cargo bench --bench gpu` (lavapipe on a
//! machine without a GPU).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use volwb::params::{RenderParams, Stage, Transfer};
use volwb::render::OffscreenRenderer;
use volwb::volume::load;
use volwb::volume::prepared::PreparedVolume;

fn tf_edit_to_image(c: &mut Criterion) {
    volwb::files::ensure_private_runtime_dir();
    let renderer = || {
        let mut r = OffscreenRenderer::new_headless().expect("a wgpu adapter (lavapipe will do)");
        r.set_prepared(PreparedVolume::new(load::load("builtin:phantom256").unwrap())).unwrap();
        r
    };
    let (mut edited, mut keeps_a, mut keeps_b) = (renderer(), renderer(), renderer());
    let bone = Transfer { range: Some([1000.0, 2000.0]), opacity: vec![[0.0, 0.0], [0.5, 0.0], [1.0, 0.9]], ..Transfer::default() };
    let lowered = Transfer { opacity: vec![[0.0, 0.0], [0.5, 0.0], [1.0, 0.85]], ..bone.clone() };
    let params =
        |transfer: &Transfer| RenderParams { stage: Stage::Composite, steps: 128, transfer: transfer.clone(), ..RenderParams::default() };
    let (a, b) = (params(&bone), params(&lowered));
    let (w, h) = (512, 512);
    for r in [&mut edited, &mut keeps_a] {
        r.render(&a, w, h).unwrap();
    }
    keeps_b.render(&b, w, h).unwrap();
    let mut group = c.benchmark_group("tf_edit");
    group.sample_size(10);
    let mut flip = false;
    group.bench_function("two_tfs_no_edit", |bench| {
        bench.iter(|| {
            flip = !flip;
            if flip { keeps_b.render(black_box(&b), w, h) } else { keeps_a.render(black_box(&a), w, h) }.unwrap()
        })
    });
    group.bench_function("two_tfs_edited", |bench| {
        bench.iter(|| {
            flip = !flip;
            edited.render(black_box(if flip { &b } else { &a }), w, h).unwrap()
        })
    });
    group.finish();
}

criterion_group!(benches, tf_edit_to_image);
criterion_main!(benches);
