//! In-process OARBF IK query time (benchmark): nets of two sizes
//! trained by the Table 5.3.1 schedule (LLM radius sets the size), then
//! 10,000 direct IK queries from a home posture, five repeats; p50 and p99
//! per repeat and their medians. Each repeat runs the dispatched code
//! (AVX-512 or AVX2 where the CPU has it) and the portable SSE2 code back
//! to back, so their ratio comes from one run; each net is timed with the
//! old fixed-point tolerance 1e-6 and the default, with the true IK RMSE
//! (the sim's FK of the answers) over the goals queried, so that the times
//! are compared at the accuracy they give. Run by bench/oarbf_query.sh.

use babble::oarbf::Query;
use babble::support::stats::{median, quantile_sorted};
use babble::Signal;
use babble_robots::scenario::Scenario;
use babble_sim::assoc::learn;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// Counts allocations, so the benchmark can say whether queries allocate.
struct Counting;
static ALLOCS: AtomicU64 = AtomicU64::new(0);
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}
#[global_allocator]
static GLOBAL: Counting = Counting;

fn main() {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "sim/scenarios/planar10-oarbf.toml".into());
    let base = Scenario::load(std::path::Path::new(&path)).expect("scenario");
    println!("OARBF IK query time, in process, direct from q_home (µs; median of 5 repeats of 10,000 queries; dispatched code: {}; sse2: the portable code, timed interleaved; tol: the fixed-point tolerance; rmse: true IK error over the 52 goals; allocations: total during the 100,000 queries)", babble::oarbf::isa_name());
    println!(
        "{:>7} {:>6} {:>6} {:>8} {:>8} {:>10} {:>10} {:>7} {:>7} {:>9} {:>12}",
        "radius",
        "units",
        "tol",
        "p50",
        "p99",
        "sse2 p50",
        "sse2 p99",
        "ratio",
        "iters",
        "rmse mm",
        "allocations"
    );
    for (radius, epochs) in [(0.14, 600u64), (0.07, 1000)] {
        let mut sc = base.clone();
        sc.learning.radius = radius;
        for b in sc.branches.iter_mut() {
            b.epochs = epochs;
        }
        let a = learn(&sc, Signal::Random, 0, 0, &mut Vec::new(), &mut |_, _| {});
        let net = a.net();
        let cfg = sc.oarbf.as_ref().unwrap();
        let (n, m) = (net.input_dim(), net.joints());
        let goals: Vec<&Vec<f64>> = sc.train.iter().chain(&sc.test).collect();
        let home = &a.branches()[0].q_home;
        let default_tol = cfg.query.fixed_point_tol;
        for tol in [1e-6, default_tol] {
            let mut params = cfg.query;
            params.fixed_point_tol = tol;
            let mut q = Query::new(params, n + m, net.units());
            let (mut qo, mut xo) = (vec![0.0; m], vec![0.0; n]);
            // [dispatched, portable] × (p50s, p99s)
            let mut p50s = [Vec::new(), Vec::new()];
            let mut p99s = [Vec::new(), Vec::new()];
            let mut iters = 0usize;
            let mut allocs = 0u64;
            let mut lat = Vec::with_capacity(10_000);
            for _ in 0..5 {
                for (path, portable) in [false, true].into_iter().enumerate() {
                    babble::oarbf::set_portable_only(portable);
                    lat.clear();
                    let before = ALLOCS.load(Ordering::Relaxed);
                    for k in 0..10_000 {
                        let g = goals[k % goals.len()];
                        let t = Instant::now();
                        let o = q.ik(net, g, home, &mut qo, &mut xo).unwrap();
                        lat.push(t.elapsed().as_nanos() as f64 / 1e3);
                        iters += o.iterations;
                    }
                    allocs += ALLOCS.load(Ordering::Relaxed) - before;
                    lat.sort_by(f64::total_cmp);
                    p50s[path].push(quantile_sorted(&lat, 0.5));
                    p99s[path].push(quantile_sorted(&lat, 0.99));
                }
            }
            babble::oarbf::set_portable_only(false);
            let med = |v: &mut Vec<f64>| median(v).expect("5 repeats");
            let (a50, a99, b50, b99) = (
                med(&mut p50s[0]),
                med(&mut p99s[0]),
                med(&mut p50s[1]),
                med(&mut p99s[1]),
            );
            let mut err2 = 0.0;
            for g in &goals {
                q.ik(net, g, home, &mut qo, &mut xo).unwrap();
                let x = sc.robot.fk_vec(&qo);
                err2 += x
                    .iter()
                    .zip(g.iter())
                    .map(|(a, b)| (a - b) * (a - b))
                    .sum::<f64>();
            }
            let rmse_mm = (err2 / goals.len() as f64).sqrt() * 1e3;
            println!(
                "{radius:>7} {:>6} {tol:>6.0e} {a50:>8.2} {a99:>8.2} {b50:>10.2} {b99:>10.2} {:>7.2} {:>7.1} {rmse_mm:>9.3} {:>12}",
                net.units(),
                b50 / a50,
                iters as f64 / 100_000.0,
                allocs
            );
        }
    }
}
