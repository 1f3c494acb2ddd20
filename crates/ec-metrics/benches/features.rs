//! Speed of the 72 EC features (36 directions, neighbourhood 7) of 512-beam scans.
//!
//! Run with `cargo bench -p ec-metrics --bench features`. The scans are the same kind the
//! numpy reference times in `scripts/ec_reference.py --bench`: uniform ranges in
//! [0.1, 25) m with 5 % invalid returns.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use ec_metrics::{EcConfig, ScanView, features_from_scan};

/// Beams per scan.
const BEAMS: usize = 512;
/// Distinct scans cycled through, so that no single scan sits in the branch predictor.
const SCANS: usize = 256;

/// Deterministic scans from a fixed linear congruential stream (no extra dependency).
fn scans() -> Vec<Vec<f32>> {
    let mut state: u64 = 0x5eed_1234_abcd_0001;
    let mut next = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    (0..SCANS)
        .map(|_| {
            (0..BEAMS)
                .map(|_| {
                    let range = 0.1 + 24.9 * next();
                    if next() < 0.05 { f32::INFINITY } else { range }
                })
                .collect()
        })
        .collect()
}

fn features(c: &mut Criterion) {
    let scans = scans();
    let config = EcConfig::paper();
    let mut out = [0.0_f32; 72];
    let mut group = c.benchmark_group("ec_features_512_beams");
    group.throughput(Throughput::Elements(1));
    let mut index = 0;
    group.bench_function("features_from_scan", |b| {
        b.iter(|| {
            index = (index + 1) % SCANS;
            let scan = ScanView::full_turn(black_box(&scans[index]), 25.0);
            features_from_scan(&scan, &config, &mut out).expect("valid scan");
            black_box(&out);
        })
    });
    group.finish();
}

criterion_group!(benches, features);
criterion_main!(benches);
