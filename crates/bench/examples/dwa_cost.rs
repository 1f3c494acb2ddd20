//! Cost of one DWA decision on a 512-beam scan of a 3 m wide corridor, as one JSON line.
//!
//! `cargo run --release -p bench --example dwa_cost`

use bench::dwa::{Dwa, DwaConfig, DwaInput, ScanView};
use std::f32::consts::PI;
use std::time::Instant;

fn main() {
    const BEAMS: usize = 512;
    let inc = 2.0 * PI / BEAMS as f32;
    // Walls at y = +-1.5 m; a 25 m range elsewhere.
    let ranges: Vec<f32> = (0..BEAMS)
        .map(|i| {
            let s = (-PI + i as f32 * inc).sin();
            if s.abs() < 1e-6 {
                25.0
            } else {
                (1.5 / s.abs()).min(25.0)
            }
        })
        .collect();
    let mut dwa = Dwa::new(DwaConfig::default()).expect("default settings are valid");
    let calls = 20_000;
    let start = Instant::now();
    let mut checksum = 0.0f32;
    for k in 0..calls {
        let choice = dwa.choose(&DwaInput {
            scan: ScanView {
                ranges: &ranges,
                angle_min: -PI,
                angle_increment: inc,
                range_max: 25.0,
            },
            goal_distance: 10.0,
            goal_angle: (k % 7) as f32 * 0.3 - 0.9,
            v: 0.3,
            w: 0.0,
        });
        checksum += choice.v + choice.w;
    }
    let per_call_us = start.elapsed().as_secs_f64() * 1e6 / calls as f64;
    println!(
        "{{\"figure\":\"dwa_decision\",\"beams\":{BEAMS},\"samples\":\"11x21\",\"us_per_call\":{per_call_us:.2},\"checksum\":{checksum:.3}}}"
    );
}
