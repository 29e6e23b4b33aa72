// Diagnostic: distribution of GB weights and per-epoch error for one run.
use babble::GoalBabbling;
use babble_sim::scenario::Scenario;
const EPOCHS: usize = 300;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let sc = Scenario::load(std::path::Path::new(&a[1])).unwrap();
    let mut p = sc.learning.clone();
    p.signal = a.get(2).map_or(babble::Signal::Random, |s| s.parse().unwrap());
    let (mut gb, _) = GoalBabbling::new(p, sc.robot.limits().to_vec(), &sc.home, &sc.x_home, sc.train.clone(), 5).unwrap();
    let mut ws = Vec::new();
    let mut x = vec![0.0; 2];
    for ep in 0..EPOCHS {
        loop {
            let q = gb.next_command().to_vec();
            sc.robot.fk(&q, &mut x);
            let o = gb.observe(&x).unwrap();
            if o.sample { ws.push(o.weight); }
            if o.epoch_done { break; }
        }
        let errs: Vec<f64> = gb.goals().iter().map(|g| { let q = gb.estimate(g).unwrap(); let y = sc.robot.fk_vec(&q); ((y[0]-g[0]).powi(2)+(y[1]-g[1]).powi(2)).sqrt() }).collect();
        if ep % (EPOCHS / 10) == 0 || ep == EPOCHS - 1 {
            let ring = |lo: f64, hi: f64| { let v: Vec<f64> = gb.goals().iter().zip(&errs).filter(|(g, _)| { let r = (g[0]*g[0]+g[1]*g[1]).sqrt(); r >= lo && r < hi }).map(|(_, e)| *e).collect(); babble::stats::rmse(&v)*1e3 };
            println!("epoch {ep} rmse {:.1} mm protos {}  rings: .35 {:.1} .5 {:.1} .65 {:.1} .8 {:.1} .95 {:.1}", babble::stats::rmse(&errs)*1e3, gb.llm().len(), ring(0.3,0.4), ring(0.45,0.55), ring(0.6,0.7), ring(0.75,0.85), ring(0.9,1.0));
        }
        gb.end_epoch(&errs).unwrap();
    }
    let errs: Vec<f64> = gb.goals().iter().map(|g| { let q = gb.estimate(g).unwrap(); let y = sc.robot.fk_vec(&q); ((y[0]-g[0]).powi(2)+(y[1]-g[1]).powi(2)).sqrt() }).collect();
    let mut idx: Vec<usize> = (0..errs.len()).collect();
    idx.sort_by(|a, b| errs[*b].partial_cmp(&errs[*a]).unwrap());
    for &i in idx.iter().take(4).chain(idx.iter().rev().take(2)) {
        let g = &gb.goals()[i];
        let q = gb.estimate(g).unwrap();
        println!("goal {:?} err {:.1} mm q {:?}", g, errs[i]*1e3, q.iter().map(|v| (v*100.0).round()/100.0).collect::<Vec<_>>());
    }
    ws.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let n = ws.len();
    println!("weights: p10 {:.3} p50 {:.3} p90 {:.3} p99 {:.3} max {:.3} zero {}", ws[n/10], ws[n/2], ws[9*n/10], ws[99*n/100], ws[n-1], ws.iter().filter(|w| **w == 0.0).count());
}
