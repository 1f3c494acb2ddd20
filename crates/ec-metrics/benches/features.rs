//! Speed of the 72 EC features (36 directions, neighbourhood 7) of 512-beam scans, and of
//! the 72 temporal features of two consecutive such scans.
//!
//! Run with `cargo bench -p ec-metrics --bench features`. The scans are the same kind the
//! numpy reference times in `scripts/ec_reference.py --bench`: uniform ranges in
//! [0.1, 25) m with 5 % invalid returns.
//!
//! After criterion's estimate it prints one JSON line with the fastest and the median of
//! many short passes over all the scans: on a shared machine a pass (about a tenth of a
//! millisecond) usually runs undisturbed, so the fastest pass is the figure least
//! inflated by other work.

use std::hint::black_box;
use std::time::Instant;

use criterion::{Criterion, Throughput, criterion_group};
use ec_metrics::{
    EcConfig, EgoMotion, ScanView, TemporalConfig, features_from_scan, temporal_features,
};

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

fn temporal(c: &mut Criterion) {
    let scans = scans();
    let config = TemporalConfig::paper();
    let motion = EgoMotion {
        dx: 0.1,
        dy: 0.01,
        dtheta: 0.05,
        dt: 0.2,
    };
    let (mut predicted, mut out) = ([0.0_f32; BEAMS], [0.0_f32; 72]);
    let mut group = c.benchmark_group("ec_temporal_512_beams");
    group.throughput(Throughput::Elements(1));
    let mut index = 0;
    group.bench_function("temporal_features", |b| {
        b.iter(|| {
            let previous = &scans[index];
            index = (index + 1) % SCANS;
            let scan = ScanView::full_turn(black_box(&scans[index]), 25.0);
            temporal_features(
                black_box(previous),
                &scan,
                &motion,
                &config,
                &mut predicted,
                &mut out,
            )
            .expect("valid scans");
            black_box(&out);
        })
    });
    group.finish();
}

/// Passes over all the scans timed by [`fastest_pass`].
const PASSES: usize = 400;

/// Prints the fastest and the median pass over the scans, in ns per scan, as JSON.
fn fastest_pass() {
    let scans = scans();
    let config = EcConfig::paper();
    let mut out = [0.0_f32; 72];
    let mut passes: Vec<f64> = (0..PASSES)
        .map(|_| {
            let start = Instant::now();
            for ranges in &scans {
                let scan = ScanView::full_turn(black_box(ranges), 25.0);
                features_from_scan(&scan, &config, &mut out).expect("valid scan");
                black_box(&out);
            }
            start.elapsed().as_nanos() as f64 / SCANS as f64
        })
        .collect();
    passes.sort_by(f64::total_cmp);
    println!(
        "{{\"bench\": \"ec_features_512_beams\", \"passes\": {PASSES}, \"fastest_pass_ns_per_scan\": {:.1}, \"median_pass_ns_per_scan\": {:.1}}}",
        passes[0],
        passes[PASSES / 2]
    );
}

criterion_group!(benches, features, temporal);

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    fastest_pass();
}
