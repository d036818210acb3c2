//! CPU-side work a user waits for when a volume changes: generating the house
//! and the phantom, building the mip chain and the macrocell grids, loading a
//! raw file; and when a transfer function changes: the TF table and the
//! skipping grids that follow it.
//! `cargo bench --bench cpu`; GPU frames are measured by `volwb bench`.

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use volwb::volume::macrocells::MacrocellGrid;
use volwb::volume::mips::MipChain;
use volwb::volume::{house, load};

fn volume_work(c: &mut Criterion) {
    let mut group = c.benchmark_group("volume");
    group.sample_size(10);
    for n in [64, 128, 256] {
        group.bench_function(format!("house{n}"), |b| b.iter(|| house::house(black_box(n))));
    }
    let house256 = house::house(256);
    group.bench_function("mip_chain_256", |b| b.iter(|| MipChain::build(black_box(&house256))));
    let mips = MipChain::build(&house256);
    group.bench_function("macrocell_grids_256", |b| b.iter(|| MacrocellGrid::build_all(black_box(mips.level(&house256, 0)))));
    let house64 = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/house64");
    if house64.exists() {
        group.bench_function("load_house64_raw", |b| b.iter(|| load::load_file(black_box(&house64)).unwrap()));
        let course = load::load_file(&house64).unwrap();
        group.bench_function("upsample_house64_x4", |b| b.iter(|| black_box(&course).upsample_nearest(4)));
    }
    group.finish();
}

/// What a TF edit costs on the CPU for a 256^3 scalar volume (SPEC §6;
/// issue target 5 ms), as `TransferState::update` in `src/render/raymarch/transfer.rs`
/// does it: the table, the occupancy of the smallest macrocells and the GPU
/// words of the grid in use (`tf_edit_256`); stage 5 then derives the shadow
/// mip's light-reach occupancy and the reach (`tf_stage5_reach_256`).
/// `tf_grids_only_256` builds every grid of every size and level, as a TF edit
/// did before they were made on demand.
fn transfer_edit(c: &mut Criterion) {
    use volwb::params::Transfer;
    use volwb::render::gpu_data::TF_TABLE_SIZE;
    use volwb::render::raymarch::transfer_table;
    use volwb::volume::f_ranges::RangeGrid;
    use volwb::volume::light_reach::LightReach;
    use volwb::volume::macrocells::CELL_SIZES;
    use volwb::volume::scalar_skip::{ScalarRanges, TfLookup};
    let mut group = c.benchmark_group("transfer");
    group.sample_size(20);
    let phantom = load::load("builtin:phantom256").unwrap();
    let mips = MipChain::build(&phantom);
    group.bench_function("phantom_256", |b| b.iter(|| load::load(black_box("builtin:phantom256")).unwrap()));
    let level0_cells = RangeGrid::build(mips.level(&phantom, 0), CELL_SIZES[0]);
    group.bench_function("scalar_ranges_256", |b| b.iter(|| ScalarRanges::build(black_box(&phantom), &mips, &level0_cells)));
    let ranges = ScalarRanges::build(&phantom, &mips, &level0_cells);
    let tf = Transfer { range: Some([990.0, 1050.0]), opacity: vec![[0.0, 0.0], [0.3, 0.05], [1.0, 0.6]], ..Transfer::default() };
    fn lookup(alpha: &[f32]) -> TfLookup<'_> {
        TfLookup { alpha, range: [990.0, 1050.0], storage_step: 2000.0 / 65535.0 }
    }
    let table = transfer_table(&tf, TF_TABLE_SIZE);
    let alpha: Vec<f32> = table.iter().map(|t| t[3]).collect();
    group.bench_function("tf_table_4096", |b| b.iter(|| transfer_table(black_box(&tf), TF_TABLE_SIZE)));
    group.bench_function("tf_grids_only_256", |b| b.iter(|| ranges.grids(&lookup(black_box(&alpha)))));
    group.bench_function("tf_occupancy_256", |b| b.iter(|| ranges.occupancy(&lookup(black_box(&alpha)))));
    let occupancy = ranges.occupancy(&lookup(&alpha));
    group.bench_function("tf_gpu_words_cell4_256", |b| b.iter(|| black_box(&occupancy).macrocell_words(&ranges, 4)));
    group.bench_function("tf_edit_256", |b| {
        b.iter(|| {
            let table = transfer_table(black_box(&tf), TF_TABLE_SIZE);
            let alpha: Vec<f32> = table.iter().map(|t| t[3]).collect();
            let occupancy = ranges.occupancy(&lookup(&alpha));
            let words = occupancy.macrocell_words(&ranges, 4);
            (table, occupancy, words)
        })
    });
    let light = glam::Vec3::new(0.3, 1.0, 0.5);
    group.bench_function("tf_stage5_reach_256", |b| b.iter(|| LightReach::build(&black_box(&occupancy).shadow(&ranges, 4), light)));
    group.finish();
}

criterion_group!(benches, volume_work, transfer_edit);
criterion_main!(benches);
