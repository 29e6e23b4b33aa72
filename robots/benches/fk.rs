//! Forward kinematics per call: the planar chains against the URDF chains
//! (UR5e, Panda, Gen3, Baxter), each at a spread of postures within its
//! limits, in the same run.

use babble_robots::planar::PlanarArm;
use babble_robots::{baxter, urdf, Robot};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::path::Path;

fn arms() -> Vec<(&'static str, Robot)> {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("data");
    let chain = |f: &str, b: &str, t: &str| Robot::Chain(urdf::load(&data.join(f), b, t).unwrap());
    vec![
        (
            "planar10",
            Robot::Planar(PlanarArm {
                links: vec![0.1; 10],
                limits: vec![[-1.5, 1.5]; 10],
            }),
        ),
        (
            "planar3",
            Robot::Planar(PlanarArm {
                links: vec![0.3; 3],
                limits: vec![[-1.5, 1.5]; 3],
            }),
        ),
        ("ur5e", chain("ur5e/ur5e.urdf", "base_link", "tool0")),
        (
            "panda",
            chain("panda/panda.urdf", "panda_link0", "panda_link8"),
        ),
        ("gen3", chain("gen3/gen3.urdf", "base_link", "tool_frame")),
        (
            "baxter",
            Robot::Chain(baxter::left_arm("left_gripper").unwrap()),
        ),
    ]
}

fn fk(c: &mut Criterion) {
    let mut g = c.benchmark_group("fk");
    for (name, robot) in arms() {
        let postures: Vec<Vec<f64>> = (0..64)
            .map(|k| {
                robot
                    .limits()
                    .iter()
                    .enumerate()
                    .map(|(i, [lo, hi])| lo + ((k * 7 + i * 13) % 31) as f64 / 30.0 * (hi - lo))
                    .collect()
            })
            .collect();
        let mut x = [0.0; 3];
        let mut k = 0;
        g.bench_function(name, |b| {
            b.iter(|| {
                robot.fk(black_box(&postures[k % 64]), &mut x);
                k += 1;
                black_box(x[0])
            })
        });
    }
    g.finish();
}

criterion_group!(benches, fk);
criterion_main!(benches);
