//! CPU-side work a user waits for when a volume changes: generating the house,
//! building the mip chain and the macrocell grids, loading a raw file.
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

criterion_group!(benches, volume_work);
criterion_main!(benches);
