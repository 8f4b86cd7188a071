//! Object input benchmarks: area-weighted sampling of a bundled 16k-triangle mesh, the PCA frame of
//! 20k and 100k points, neighbour-PCA normals of a 20k-point cloud, and a full `load_object` of a
//! bundled STL against the bare file read (the baseline of the same run).

// `criterion_group!` generates a public function without documentation.
#![allow(missing_docs)]

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use tagrasp_pipeline::PcaFrame;
use tagrasp_pipeline::catalogue::Catalogue;
use tagrasp_pipeline::input::{LoadOptions, NORMAL_NEIGHBOURS, estimate_normals, load_object};
use tagrasp_pipeline::sampling::sample_surface;

fn benches(c: &mut Criterion) {
    let catalogue = Catalogue::bundled().expect("bundled catalogue");
    let entry = catalogue.find("mug").expect("mug in the catalogue");
    let object = load_object(&entry.mesh, &entry.name, &LoadOptions::default()).expect("mug loads");
    let mesh = object.mesh.clone().expect("a mesh");
    eprintln!(
        "mesh {}: {} triangles, {} vertices",
        entry.mesh.display(),
        mesh.triangles.len(),
        mesh.vertices.len()
    );

    c.bench_function("sample_surface 20k points, 16k-triangle mesh", |b| {
        b.iter(|| sample_surface(black_box(&mesh), 20_000, 0).unwrap())
    });

    let mut pca = c.benchmark_group("PcaFrame::from_points");
    for n in [20_000usize, 100_000] {
        let (points, _) = sample_surface(&mesh, n, 1).unwrap();
        pca.bench_with_input(BenchmarkId::from_parameter(n), &points, |b, p| {
            b.iter(|| PcaFrame::from_points(black_box(p)).unwrap())
        });
    }
    pca.finish();

    c.bench_function("estimate_normals 20k-point cloud (k = 16)", |b| {
        b.iter(|| estimate_normals(black_box(&object.points), NORMAL_NEIGHBOURS))
    });

    let mut load = c.benchmark_group("load bundled STL (mug, 16k triangles)");
    load.bench_function("baseline: std::fs::read", |b| {
        b.iter(|| std::fs::read(black_box(&entry.mesh)).unwrap())
    });
    load.bench_function("load_object, 20k points", |b| {
        b.iter(|| load_object(black_box(&entry.mesh), "mug", &LoadOptions::default()).unwrap())
    });
    load.finish();
}

criterion_group! {
    name = input;
    config = Criterion::default()
        .sample_size(30)
        .warm_up_time(std::time::Duration::from_secs(1))
        .measurement_time(std::time::Duration::from_secs(3));
    targets = benches
}
criterion_main!(input);
