//! Per-sample LLM cost at 50, 200, 800 and 3200 prototypes (planar10 shapes:
//! n = 2, m = 10). Prototypes are laid out at constant density (one per
//! r × r cell) over a growing area, as happens when a map grows; the cost of
//! one training step and one prediction should stay flat. The full-sum
//! prediction is measured alongside as the reference the cut-off replaces.

use babble::goal_babbling::llm::{Llm, Scratch};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};

use std::hint::black_box;

const R: f64 = 0.1;

fn map_with(p: usize) -> (Llm, Vec<[f64; 2]>) {
    let side = (p as f64).sqrt().ceil() as usize;
    let q0 = [0.1; 10];
    let mut l = Llm::new(&[0.0, 0.0], &q0, R, 0.3).unwrap();
    let mut k = 0;
    'outer: for i in 0..side {
        for j in 0..side {
            if l.len() >= p {
                break 'outer;
            }
            let x = [i as f64 * R * 1.01, j as f64 * R * 1.01];
            let q: Vec<f64> = (0..10)
                .map(|a| (x[0] * (a as f64 + 1.0)).sin() + x[1])
                .collect();
            l.train(&x, &q, 0.5).unwrap();
            k += 1;
        }
    }
    assert!(k > 0);
    let extent = side as f64 * R;
    // Query points spread over the map's interior.
    let pts = (0..64)
        .map(|i| {
            let f = (i as f64 * 0.618_033_988_7) % 1.0;
            let g = (i as f64 * 0.414_213_562_3) % 1.0;
            [f * extent * 0.9, g * extent * 0.9]
        })
        .collect();
    (l, pts)
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("llm_per_sample");
    for p in [50usize, 200, 800, 3200] {
        let (map, pts) = map_with(p);
        assert!(map.len() >= p, "built {} prototypes", map.len());
        let mut out = [0.0; 10];
        let mut s = Scratch::default();
        group.bench_with_input(BenchmarkId::new("predict", p), &p, |b, _| {
            let mut i = 0;
            b.iter(|| {
                i = (i + 1) % pts.len();
                map.predict_into(black_box(&pts[i]), &mut out, &mut s)
                    .unwrap();
                black_box(out[0])
            })
        });
        group.bench_with_input(BenchmarkId::new("predict_full_sum", p), &p, |b, _| {
            let mut i = 0;
            b.iter(|| {
                i = (i + 1) % pts.len();
                black_box(map.predict_full(black_box(&pts[i])).unwrap()[0])
            })
        });
        let mut trained = map.clone();
        let q = [0.2; 10];
        group.bench_with_input(BenchmarkId::new("train", p), &p, |b, _| {
            let mut i = 0;
            b.iter(|| {
                i = (i + 1) % pts.len();
                // Tiny weight: measures the step's cost without reshaping the map.
                trained.train(black_box(&pts[i]), &q, 1e-9).unwrap();
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
