//! The learner the daemon hosts: plain Goal Babbling (one home posture, one
//! LLM), or associative Goal Babbling (thesis §5.2–5.3: solution branches,
//! one LLM per home posture, all feeding one OARBF) when the scenario has an
//! `[oarbf]` section, or Goal Babbling that opens its own branches over a
//! whole reachable region when it has `[discovery]`. All persist through
//! the same checksummed envelope, told apart by its kind.

use babble::discovery::branches::BranchingGb;
use babble::discovery::branches::DiscoveryError;
use babble::goal_babbling::learner::StepOutcome;
use babble::oarbf::associative::{AssociativeError, AssociativeGb};
use babble::support::persist::{self, Kind, PersistError};
use babble::GoalBabbling;

/// What a learner of any kind refuses: a branch's learner, the associative
/// learner, or the branching learner and its net.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LearnError {
    #[error(transparent)]
    Babble(#[from] babble::BabbleError),
    #[error(transparent)]
    Associative(#[from] AssociativeError),
    #[error(transparent)]
    Discovery(#[from] DiscoveryError),
}

/// One per daemon, so the size difference of the variants does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Learner {
    Single(GoalBabbling),
    Assoc(AssociativeGb),
    Branching(BranchingGb),
}

impl Learner {
    /// The exploring learner (the active branch's).
    pub fn gb(&self) -> &GoalBabbling {
        match self {
            Learner::Single(gb) => gb,
            Learner::Assoc(a) => a.active_gb(),
            Learner::Branching(b) => b.branch(b.active()),
        }
    }

    pub fn gb_mut(&mut self) -> &mut GoalBabbling {
        match self {
            Learner::Single(gb) => gb,
            Learner::Assoc(a) => a.active_gb_mut(),
            Learner::Branching(b) => b.active_gb_mut(),
        }
    }

    pub fn assoc(&self) -> Option<&AssociativeGb> {
        match self {
            Learner::Assoc(a) => Some(a),
            _ => None,
        }
    }

    pub fn assoc_mut(&mut self) -> Option<&mut AssociativeGb> {
        match self {
            Learner::Assoc(a) => Some(a),
            _ => None,
        }
    }

    pub fn branching(&self) -> Option<&BranchingGb> {
        match self {
            Learner::Branching(b) => Some(b),
            _ => None,
        }
    }

    /// Noise-free IK estimate (rad, clamped): the branch [`BranchingGb`]
    /// picks for `x`, else the exploring learner's.
    pub fn estimate(&self, x: &[f64]) -> Result<Vec<f64>, babble::goal_babbling::llm::LlmError> {
        match self {
            Learner::Branching(b) => b.estimate(x),
            _ => self.gb().estimate(x),
        }
    }

    /// The validation RMSE of the epoch that ended last (m): over the
    /// exploring learner's goal errors at that end (validated then, or the
    /// latest trial or validation: SPEC §3.3); with branches it opened
    /// itself, the RMSE of every goal's best error over the branches.
    pub fn val_rmse(&self) -> f64 {
        match self {
            Learner::Branching(b) => babble::support::stats::rmse(&b.best_errors()),
            _ => babble::support::stats::rmse(self.gb().epoch_errors()),
        }
    }

    /// The goals to validate at this epoch's end (the exploring learner's
    /// plan).
    pub fn validation_plan(&mut self, out: &mut Vec<usize>) {
        match self {
            Learner::Branching(b) => b.validation_plan(out),
            _ => self.gb_mut().validation_plan(out),
        }
    }

    pub fn next_command(&mut self) -> &[f64] {
        match self {
            Learner::Single(gb) => gb.next_command(),
            Learner::Assoc(a) => a.next_command(),
            Learner::Branching(b) => b.next_command(),
        }
    }

    /// Trains on the pending command's observation (m); the associative
    /// learner trains its OARBF on the same sample.
    pub fn observe(&mut self, x: &[f64]) -> Result<StepOutcome, LearnError> {
        match self {
            Learner::Single(gb) => Ok(gb.observe(x)?),
            Learner::Assoc(a) => Ok(a.observe(x)?),
            Learner::Branching(b) => Ok(b.observe(x)?),
        }
    }

    /// A posture (rad) observed at `x` (m) that was not a sample or check
    /// the learner asked for (validation, test, demo try): the branching
    /// learner keeps it among the postures it opens branches at and
    /// anchors its answers on; the others need nothing.
    pub fn observed(&mut self, q: &[f64], x: &[f64]) {
        if let Learner::Branching(b) = self {
            b.observed(q, x);
        }
    }

    pub fn end_epoch(&mut self, validation_errors: &[f64]) -> Result<(), LearnError> {
        match self {
            Learner::Single(gb) => Ok(gb.end_epoch(validation_errors)?),
            Learner::Assoc(a) => Ok(a.end_epoch(validation_errors)?),
            Learner::Branching(b) => Ok(b.end_epoch(validation_errors)?),
        }
    }

    /// Epochs over all branches.
    pub fn epoch(&self) -> u64 {
        match self {
            Learner::Single(gb) => gb.epoch(),
            Learner::Assoc(a) => a.epochs_total(),
            Learner::Branching(b) => b.epoch(),
        }
    }

    /// Samples over all branches.
    pub fn samples(&self) -> u64 {
        match self {
            Learner::Single(gb) => gb.samples(),
            Learner::Assoc(a) => a.samples_total(),
            Learner::Branching(b) => b.samples(),
        }
    }

    /// Index of the exploring branch (0 for plain Goal Babbling).
    pub fn branch(&self) -> usize {
        match self {
            Learner::Single(_) => 0,
            Learner::Assoc(a) => a.active(),
            Learner::Branching(b) => b.active(),
        }
    }

    /// Solution branches (1 for plain Goal Babbling).
    pub fn branches(&self) -> usize {
        match self {
            Learner::Single(_) => 1,
            Learner::Assoc(a) => a.branches().len(),
            Learner::Branching(b) => b.branch_count(),
        }
    }

    /// The OARBF the branches feed, if the learner has one.
    pub fn net(&self) -> Option<&babble::oarbf::Oarbf> {
        match self {
            Learner::Single(_) => None,
            Learner::Assoc(a) => Some(a.net()),
            Learner::Branching(b) => b.net(),
        }
    }

    pub fn units(&self) -> usize {
        self.net().map_or(0, |n| n.units())
    }

    pub fn encode(&self) -> Result<Vec<u8>, PersistError> {
        match self {
            Learner::Single(gb) => persist::encode(Kind::GoalBabbling, gb),
            Learner::Assoc(a) => persist::encode(Kind::AssociativeGb, a),
            Learner::Branching(b) => match b.net() {
                Some(net) => persist::encode(Kind::BranchingNet, &(b, net)),
                None => persist::encode(Kind::BranchingGb, b),
            },
        }
    }

    /// Decodes either kind (the header says which).
    pub fn decode(bytes: &[u8]) -> Result<Learner, PersistError> {
        let kind = persist::kind_of(bytes);
        if kind == Some(Kind::AssociativeGb as u32) {
            Ok(Learner::Assoc(persist::decode(Kind::AssociativeGb, bytes)?))
        } else if kind == Some(Kind::BranchingNet as u32) {
            let (mut b, net): (BranchingGb, babble::oarbf::Oarbf) =
                persist::decode(Kind::BranchingNet, bytes)?;
            b.restore_net(net);
            Ok(Learner::Branching(b))
        } else if kind == Some(Kind::BranchingGb as u32) {
            Ok(Learner::Branching(persist::decode(
                Kind::BranchingGb,
                bytes,
            )?))
        } else {
            Ok(Learner::Single(persist::decode(Kind::GoalBabbling, bytes)?))
        }
    }
}
