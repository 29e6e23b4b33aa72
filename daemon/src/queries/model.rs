//! The model snapshot the query thread answers from: every branch's map,
//! the chooser, anchors and forward check, and the net.

use crate::learner::Learner;
use arc_swap::ArcSwap;
use babble::discovery::anchors::Anchors;
use babble::discovery::branches::BranchChooser;
use babble::discovery::forward_check::ForwardCheck;
use babble::goal_babbling::llm::{Llm, Scratch};
use babble::oarbf::{Oarbf, Query, QueryParams};
use std::sync::Arc;

/// One solution branch as queries see it.
pub struct BranchModel {
    /// Home posture (rad) and where the robot observed it (m).
    pub q_home: Vec<f64>,
    pub x_home: Vec<f64>,
    pub llm: Llm,
}

/// What queries are answered from; replaced wholesale by the loop.
pub struct Model {
    pub branches: Vec<Arc<BranchModel>>,
    /// The exploring branch.
    pub active: usize,
    pub net: Option<Arc<Oarbf>>,
    /// With branch discovery: which branch answers a target by default.
    pub chooser: Option<Arc<BranchChooser>>,
    /// With branch discovery: the observed samples LLM answers are
    /// anchored on (`babble::discovery::anchors`), copied once per epoch, and the
    /// learner's epoch when copied.
    /// With the anchors' index for the forward check of the default
    /// answer (`babble::discovery::forward_check`).
    pub anchors: Option<(u64, Arc<Anchors>, Arc<ForwardCheck>)>,
    pub query: QueryParams,
    pub joint_limits: Vec<[f64; 2]>,
    /// The robot's latest measured posture (rad) and observed position
    /// (m); empty before the first state.
    pub q_now: Vec<f64>,
    pub x_now: Vec<f64>,
}

/// `prev`'s net when it is the same revision as `net`, else a copy.
fn share_net(prev: Option<&Model>, net: &Oarbf) -> Arc<Oarbf> {
    match prev.and_then(|p| p.net.as_ref()) {
        Some(p) if p.revision() == net.revision() => p.clone(),
        _ => Arc::new(net.clone()),
    }
}

impl Model {
    /// A snapshot of the learner. What did not change since `prev` is
    /// shared with it, not copied: each branch's map and the net when
    /// their revision is unchanged
    /// ([`babble::support::revision`]), the chooser when its goals and
    /// errors are, the anchors within an epoch. While the arm moves
    /// nothing changes, and a snapshot copies nothing but the posture.
    pub fn of(
        learner: &Learner,
        prev: Option<&Model>,
        query: QueryParams,
        joint_limits: &[[f64; 2]],
        q_now: &[f64],
        x_now: &[f64],
    ) -> Model {
        // Branch k of `prev` when its map is the same revision, else a copy.
        let share = |k: usize, q: &[f64], x: &[f64], llm: &Llm| match prev
            .and_then(|p| p.branches.get(k))
        {
            Some(m) if m.llm.revision() == llm.revision() && m.q_home == q && m.x_home == x => {
                m.clone()
            }
            _ => Arc::new(BranchModel {
                q_home: q.to_vec(),
                x_home: x.to_vec(),
                llm: llm.clone(),
            }),
        };
        let mut chooser = None;
        let mut anchors = None;
        let (branches, active, net) = match learner {
            Learner::Single(gb) => (vec![share(0, &[], &[], gb.llm())], 0, None),
            // A branch is copied when it learned since `prev` (several may
            // have explored between two snapshots, or returned to a snapshot).
            Learner::Branching(b) => {
                chooser = match prev.and_then(|p| p.chooser.as_ref()) {
                    Some(c) if b.chooser_unchanged(c) => Some(c.clone()),
                    _ => Some(Arc::new(b.chooser())),
                };
                anchors = match prev.and_then(|p| p.anchors.as_ref()) {
                    Some((e, a, c)) if *e == b.epoch() => Some((*e, a.clone(), c.clone())),
                    _ => Some((
                        b.epoch(),
                        Arc::new(b.anchors().clone()),
                        Arc::new(b.forward_check()),
                    )),
                };
                let branches = (0..b.branch_count())
                    .map(|k| {
                        let (q, x) = b.home(k);
                        share(k, q, x, b.branch(k).llm())
                    })
                    .collect();
                let net = b.net().map(|n| share_net(prev, n));
                (branches, b.active(), net)
            }
            Learner::Assoc(a) => {
                let branches = a
                    .branches()
                    .iter()
                    .enumerate()
                    .map(|(k, b)| share(k, &b.q_home, &b.x_home, b.gb.llm()))
                    .collect();
                (branches, a.active(), Some(share_net(prev, a.net())))
            }
        };
        Model {
            branches,
            active,
            net,
            chooser,
            anchors,
            query,
            joint_limits: joint_limits.to_vec(),
            q_now: q_now.to_vec(),
            x_now: x_now.to_vec(),
        }
    }

    /// The branch whose home posture is nearest to `q`, each joint scaled
    /// by its range (the branch an answer lies in).
    pub(super) fn nearest_branch(&self, q: &[f64]) -> usize {
        let d = |h: &[f64]| -> f64 {
            h.iter()
                .zip(q)
                .zip(&self.joint_limits)
                .map(|((a, b), [lo, hi])| ((a - b) / (hi - lo)).powi(2))
                .sum()
        };
        (0..self.branches.len())
            .min_by(|&a, &b| d(&self.branches[a].q_home).total_cmp(&d(&self.branches[b].q_home)))
            .unwrap_or(0)
    }

    /// Whether `x` (m) lies more than 2r from every branch's prototypes.
    pub(super) fn outside_learned(&self, x: &[f64]) -> Option<f64> {
        let d = self
            .branches
            .iter()
            .filter_map(|b| b.llm.nearest_distance(x).ok())
            .fold(f64::INFINITY, f64::min);
        let r = self.branches[self.active].llm.radius();
        (d > 2.0 * r).then_some(d)
    }
}

/// Scratch space of the query thread: nothing is allocated per query
/// (the OARBF buffers grow only when the net outgrows them).
pub struct Scratches {
    pub(super) llm: Scratch,
    pub(super) net: Query,
    pub(super) q: Vec<f64>,
    pub(super) x: Vec<f64>,
    pub(super) start: Vec<f64>,
    pub(super) x_from: Vec<f64>,
}

impl Scratches {
    pub fn new(joints: usize, dim: usize) -> Self {
        Scratches {
            llm: Scratch::default(),
            net: Query::new(QueryParams::default(), joints + dim, 1024),
            q: vec![0.0; joints],
            x: vec![0.0; dim],
            start: vec![0.0; joints.max(dim)],
            x_from: vec![0.0; dim],
        }
    }
}

pub type SharedModel = Arc<ArcSwap<Model>>;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::startup::new_learner;
    use babble_robots::scenario::Scenario;

    fn scenario(path: &str, extra: &str) -> Scenario {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let text = std::fs::read_to_string(root.join(path)).unwrap() + extra;
        Scenario::parse(&text, &root.join(path).to_string_lossy()).unwrap()
    }

    fn learn(l: &mut Learner, sc: &Scenario, samples: usize) {
        for _ in 0..samples {
            let q = l.next_command().to_vec();
            l.observe(&sc.robot.fk_vec(&q)).unwrap();
        }
    }

    fn snapshot(l: &Learner, sc: &Scenario, prev: Option<&Model>) -> Model {
        let limits = sc.robot.limits().to_vec();
        Model::of(
            l,
            prev,
            QueryParams::default(),
            &limits,
            &sc.home,
            &sc.x_home,
        )
    }

    /// Two snapshots with no sample between them share every map, the net,
    /// the chooser and the anchors; after one sample the net and the
    /// exploring branch are new copies equal to the learner's, and the
    /// other branches are still shared.
    #[test]
    fn a_snapshot_copies_only_what_changed() {
        let net = "\n[oarbf]\nbeta_x = 20.0\ne_th = 0.001\nmax_iterations = 200\n";
        for (path, extra) in [
            ("tests/scenarios/planar10-branches.toml", ""),
            ("sim/scenarios/planar10-60deg-whole.toml", net),
        ] {
            let sc = scenario(path, extra);
            let mut l = new_learner(&sc, &sc.x_home).unwrap();
            learn(&mut l, &sc, 300);
            let a = snapshot(&l, &sc, None);
            let b = snapshot(&l, &sc, Some(&a));
            assert_eq!(a.branches.len(), b.branches.len());
            for (x, y) in a.branches.iter().zip(&b.branches) {
                assert!(Arc::ptr_eq(x, y), "{path}: an unchanged branch was copied");
            }
            assert!(Arc::ptr_eq(
                a.net.as_ref().unwrap(),
                b.net.as_ref().unwrap()
            ));
            if let Some(c) = &a.chooser {
                assert!(Arc::ptr_eq(c, b.chooser.as_ref().unwrap()));
                assert!(Arc::ptr_eq(
                    &a.anchors.as_ref().unwrap().1,
                    &b.anchors.as_ref().unwrap().1
                ));
            }
            let active = l.branch();
            learn(&mut l, &sc, 1);
            let c = snapshot(&l, &sc, Some(&b));
            let cn = c.net.as_ref().unwrap();
            assert!(
                !Arc::ptr_eq(b.net.as_ref().unwrap(), cn),
                "{path}: a trained net was shared"
            );
            assert!(**cn == *l.net().unwrap() && cn.revision() == l.net().unwrap().revision());
            for (k, (x, y)) in b.branches.iter().zip(&c.branches).enumerate() {
                assert_eq!(
                    Arc::ptr_eq(x, y),
                    k != active,
                    "{path}: branch {k} (exploring: {active})"
                );
            }
            assert_eq!(c.branches[active].llm, *l.gb().llm());
        }
    }
}
