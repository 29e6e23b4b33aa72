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
    /// (samples, epoch) of the branch's learner when copied: a branch whose
    /// pair is unchanged is shared with the next snapshot, not copied.
    pub version: [u64; 2],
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

impl Model {
    /// A snapshot of the learner. Branches that did not change since
    /// `prev` (all but the active one and the one active in `prev`) are
    /// shared with it, not copied.
    pub fn of(
        learner: &Learner,
        prev: Option<&Model>,
        query: QueryParams,
        joint_limits: &[[f64; 2]],
        q_now: &[f64],
        x_now: &[f64],
    ) -> Model {
        let fresh = |q: &[f64], x: &[f64], llm: &Llm| {
            Arc::new(BranchModel {
                q_home: q.to_vec(),
                x_home: x.to_vec(),
                llm: llm.clone(),
                version: [0, 0],
            })
        };
        let mut chooser = None;
        let mut anchors = None;
        let (branches, active, net) = match learner {
            Learner::Single(gb) => (vec![fresh(&[], &[], gb.llm())], 0, None),
            // A branch is copied when it learned since `prev` (several may
            // have explored between two snapshots, or returned to a snapshot).
            Learner::Branching(b) => {
                chooser = Some(Arc::new(b.chooser()));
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
                        let gb = b.branch(k);
                        let version = [gb.samples(), gb.epoch()];
                        match prev.and_then(|p| p.branches.get(k)) {
                            Some(m) if m.version == version && m.llm.len() == gb.llm().len() => {
                                m.clone()
                            }
                            _ => {
                                let (q, x) = b.home(k);
                                Arc::new(BranchModel {
                                    q_home: q.to_vec(),
                                    x_home: x.to_vec(),
                                    llm: gb.llm().clone(),
                                    version,
                                })
                            }
                        }
                    })
                    .collect();
                (branches, b.active(), b.net().map(|n| Arc::new(n.clone())))
            }
            Learner::Assoc(a) => {
                let keep = prev.filter(|p| p.branches.len() == a.branches().len());
                let branches = a
                    .branches()
                    .iter()
                    .enumerate()
                    .map(|(k, b)| match keep {
                        Some(p) if k != a.active() && k != p.active => p.branches[k].clone(),
                        _ => fresh(&b.q_home, &b.x_home, b.gb.llm()),
                    })
                    .collect();
                (branches, a.active(), Some(Arc::new(a.net().clone())))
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
