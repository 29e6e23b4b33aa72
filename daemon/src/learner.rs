//! The learner the daemon hosts: plain Goal Babbling (one home posture, one
//! LLM), or associative Goal Babbling (thesis §5.2–5.3: solution branches,
//! one LLM per home posture, all feeding one OARBF) when the scenario has an
//! `[oarbf]` section. Both persist through the same checksummed envelope,
//! told apart by its kind.

use babble::associative::{AssociativeError, AssociativeGb};
use babble::babbling::StepOutcome;
use babble::persist::{self, Kind, PersistError};
use babble::GoalBabbling;

/// One per daemon, so the size difference of the variants does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Learner {
    Single(GoalBabbling),
    Assoc(AssociativeGb),
}

impl Learner {
    /// The exploring learner (the active branch's).
    pub fn gb(&self) -> &GoalBabbling {
        match self {
            Learner::Single(gb) => gb,
            Learner::Assoc(a) => a.active_gb(),
        }
    }

    pub fn gb_mut(&mut self) -> &mut GoalBabbling {
        match self {
            Learner::Single(gb) => gb,
            Learner::Assoc(a) => a.active_gb_mut(),
        }
    }

    pub fn assoc(&self) -> Option<&AssociativeGb> {
        match self {
            Learner::Single(_) => None,
            Learner::Assoc(a) => Some(a),
        }
    }

    pub fn assoc_mut(&mut self) -> Option<&mut AssociativeGb> {
        match self {
            Learner::Single(_) => None,
            Learner::Assoc(a) => Some(a),
        }
    }

    pub fn next_command(&mut self) -> &[f64] {
        match self {
            Learner::Single(gb) => gb.next_command(),
            Learner::Assoc(a) => a.next_command(),
        }
    }

    /// Trains on the pending command's observation (m); the associative
    /// learner trains its OARBF on the same sample.
    pub fn observe(&mut self, x: &[f64]) -> Result<StepOutcome, AssociativeError> {
        match self {
            Learner::Single(gb) => Ok(gb.observe(x)?),
            Learner::Assoc(a) => a.observe(x),
        }
    }

    pub fn end_epoch(&mut self, validation_errors: &[f64]) -> Result<(), AssociativeError> {
        match self {
            Learner::Single(gb) => Ok(gb.end_epoch(validation_errors)?),
            Learner::Assoc(a) => a.end_epoch(validation_errors),
        }
    }

    /// Epochs over all branches.
    pub fn epoch(&self) -> u64 {
        match self {
            Learner::Single(gb) => gb.epoch(),
            Learner::Assoc(a) => a.epochs_total(),
        }
    }

    /// Samples over all branches.
    pub fn samples(&self) -> u64 {
        match self {
            Learner::Single(gb) => gb.samples(),
            Learner::Assoc(a) => a.samples_total(),
        }
    }

    /// Index of the exploring branch (0 for plain Goal Babbling).
    pub fn branch(&self) -> usize {
        self.assoc().map_or(0, |a| a.active())
    }

    pub fn units(&self) -> usize {
        self.assoc().map_or(0, |a| a.net().units())
    }

    pub fn encode(&self) -> Result<Vec<u8>, PersistError> {
        match self {
            Learner::Single(gb) => persist::encode(Kind::GoalBabbling, gb),
            Learner::Assoc(a) => persist::encode(Kind::AssociativeGb, a),
        }
    }

    /// Decodes either kind (the header says which).
    pub fn decode(bytes: &[u8]) -> Result<Learner, PersistError> {
        if persist::kind_of(bytes) == Some(Kind::AssociativeGb as u32) {
            Ok(Learner::Assoc(persist::decode(Kind::AssociativeGb, bytes)?))
        } else {
            Ok(Learner::Single(persist::decode(Kind::GoalBabbling, bytes)?))
        }
    }
}
