//! Floods a running babbled with IK queries and reports round-trip latency
//! (µs, p50/p99/max) and queries/s. For benchmarks (bench/loop.sh), not tests.
//! Usage: ik-flood PREFIX SECONDS

use babble_tests::client::Client;
use std::time::{Duration, Instant};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let (prefix, secs) = (
        a.get(1).expect("usage: ik-flood PREFIX SECONDS"),
        a.get(2).map_or(10.0, |s| s.parse().unwrap()),
    );
    let c = Client::new(prefix);
    // Warm up (connections), then measure.
    for _ in 0..50 {
        c.ik(&[0.0, 0.6])
            .expect("no answer: is babbled running on this prefix?");
    }
    let mut rt = Vec::new();
    let end = Instant::now() + Duration::from_secs_f64(secs);
    let t0 = Instant::now();
    let mut i = 0u64;
    while Instant::now() < end {
        let x = [
            0.3 * ((i % 7) as f64 / 7.0 - 0.5),
            0.5 + 0.2 * ((i % 5) as f64 / 5.0),
        ];
        let s = Instant::now();
        c.ik(&x).expect("IK answer");
        rt.push(s.elapsed().as_nanos() as f64 / 1e3);
        i += 1;
    }
    let wall = t0.elapsed().as_secs_f64();
    rt.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let q = |p: f64| rt[((rt.len() as f64 * p) as usize).min(rt.len() - 1)];
    println!(
        "{} queries, {:.0}/s, round trip p50 {:.1} us, p99 {:.1} us, max {:.1} us",
        rt.len(),
        rt.len() as f64 / wall,
        q(0.5),
        q(0.99),
        rt[rt.len() - 1]
    );
}
