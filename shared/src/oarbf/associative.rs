//! Associative Goal Babbling (thesis §5.2–5.3, SPEC §3.6): several solution
//! branches — one Goal-Babbling learner (one LLM) per home posture — all
//! feeding one OARBF through parameter sharing. Only the active branch
//! explores; switching the home posture starts or resumes another branch.
//! Units: metres, radians.

use crate::goal_babbling::learner::{BabbleError, GoalBabbling, Limits, StepOutcome};
use crate::oarbf::{Oarbf, OarbfError};
use crate::params::LearningParams;
use serde::{Deserialize, Serialize};
use thiserror::Error;

#[derive(Debug, Error, PartialEq)]
pub enum AssociativeError {
    #[error(transparent)]
    Babble(#[from] BabbleError),
    #[error(transparent)]
    Oarbf(#[from] OarbfError),
    #[error("no branch {0}: there are {1}")]
    NoBranch(usize, usize),
    #[error("a branch named {0:?} exists already")]
    Duplicate(String),
}

/// One solution branch: its home posture and its learner.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Branch {
    pub name: String,
    pub q_home: Vec<f64>,
    pub x_home: Vec<f64>,
    pub gb: GoalBabbling,
    /// The branch has explored at least once (its home unit is in the net).
    pub started: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AssociativeGb {
    branches: Vec<Branch>,
    active: usize,
    net: Oarbf,
    /// What a branch added later starts with: the learning parameters, the
    /// joint limits (rad), the training goals given at construction (m)
    /// and the run's seed.
    params: LearningParams,
    limits: Limits,
    goals: Vec<Vec<f64>>,
    seed: u64,
}

impl AssociativeGb {
    /// `homes`: (name, q_home, x_home) per branch; the first starts active.
    /// Every branch gets the same training goals and its own seed stream.
    /// The net's first unit is the first branch's home (§5.1); η and r are
    /// the LLMs' (one parameter set for both learners, §5.2).
    pub fn new(
        params: LearningParams,
        limits: Limits,
        homes: &[(String, Vec<f64>, Vec<f64>)],
        goals: Vec<Vec<f64>>,
        task_bounds: &[[f64; 2]],
        beta_x: f64,
        seed: u64,
    ) -> Result<Self, AssociativeError> {
        let Some(first) = homes.first() else {
            return Err(BabbleError::Setup("at least one home posture is needed".into()).into());
        };
        let net = Oarbf::new(task_bounds, &limits, &first.2, &first.1, beta_x, params.eta)?;
        let mut a = AssociativeGb {
            branches: Vec::with_capacity(homes.len()),
            active: 0,
            net,
            params,
            limits,
            goals,
            seed,
        };
        for (name, q, x) in homes {
            a.push_branch(name, q, x)?;
        }
        a.branches[0].started = true;
        Ok(a)
    }

    fn push_branch(&mut self, name: &str, q: &[f64], x: &[f64]) -> Result<usize, AssociativeError> {
        if self.find(name).is_some() {
            return Err(AssociativeError::Duplicate(name.to_string()));
        }
        let k = self.branches.len();
        let s = crate::support::seeds::branch(self.seed, k);
        let (mut gb, _) = GoalBabbling::new(
            self.params.clone(),
            self.limits.clone(),
            q,
            x,
            self.goals.clone(),
            s,
        )?;
        gb.set_sample_log(true);
        self.branches.push(Branch {
            name: name.to_string(),
            q_home: q.to_vec(),
            x_home: x.to_vec(),
            gb,
            started: false,
        });
        Ok(k)
    }

    /// A new solution branch at home posture `q_home` (rad), where the robot
    /// observed `x_home` (m); it explores once [`switch_to`](Self::switch_to)
    /// selects it. Same parameters, training goals and seed stream rule as
    /// the branches given to [`new`](Self::new). Returns its index.
    pub fn add_branch(
        &mut self,
        name: &str,
        q_home: &[f64],
        x_home: &[f64],
    ) -> Result<usize, AssociativeError> {
        self.push_branch(name, q_home, x_home)
    }

    /// The branch named `name`.
    pub fn find(&self, name: &str) -> Option<usize> {
        self.branches.iter().position(|b| b.name == name)
    }

    /// Epochs and samples over all branches.
    pub fn epochs_total(&self) -> u64 {
        self.branches.iter().map(|b| b.gb.epoch()).sum()
    }
    pub fn samples_total(&self) -> u64 {
        self.branches.iter().map(|b| b.gb.samples()).sum()
    }

    pub fn net(&self) -> &Oarbf {
        &self.net
    }

    /// An explicit βq for the net instead of Eq. 5.2's n/m·βx (see
    /// [`Oarbf::set_beta_q`]); only before the first sample.
    pub fn set_beta_q(&mut self, beta_q: f64) -> Result<(), AssociativeError> {
        if self.samples_total() > 0 {
            return Err(BabbleError::Setup(
                "beta_q can only be set before the net has learned anything".into(),
            )
            .into());
        }
        self.net.set_beta_q(beta_q)?;
        Ok(())
    }
    pub fn branches(&self) -> &[Branch] {
        &self.branches
    }
    pub fn active(&self) -> usize {
        self.active
    }
    pub fn active_gb(&self) -> &GoalBabbling {
        &self.branches[self.active].gb
    }
    pub fn active_gb_mut(&mut self) -> &mut GoalBabbling {
        &mut self.branches[self.active].gb
    }

    /// Switches the home posture to branch `b` (§5.3): the branch's learner
    /// takes over exploration; the first time, its LLM's first prototype
    /// (at its home) also becomes an OARBF unit.
    pub fn switch_to(&mut self, b: usize) -> Result<(), AssociativeError> {
        let n = self.branches.len();
        let br = self
            .branches
            .get_mut(b)
            .ok_or(AssociativeError::NoBranch(b, n))?;
        if !br.started {
            self.net.add_unit(&br.x_home, &br.q_home)?;
            br.started = true;
        }
        self.active = b;
        Ok(())
    }

    /// The active branch's next command (radians).
    pub fn next_command(&mut self) -> &[f64] {
        self.branches[self.active].gb.next_command()
    }

    /// Observation of the pending command: trains the active LLM, then the
    /// net on the same sample (adding a unit if the LLM inserted one).
    pub fn observe(&mut self, x: &[f64]) -> Result<StepOutcome, AssociativeError> {
        let out = self.branches[self.active].gb.observe(x)?;
        self.feed()?;
        Ok(out)
    }

    /// Epoch end of the active branch (validation errors per goal), with
    /// its OEMR replays fed to the net as well.
    pub fn end_epoch(&mut self, validation_errors: &[f64]) -> Result<(), AssociativeError> {
        self.branches[self.active].gb.end_epoch(validation_errors)?;
        self.feed()
    }

    fn feed(&mut self) -> Result<(), AssociativeError> {
        Ok(feed_net(&mut self.branches[self.active].gb, &mut self.net)?)
    }
}

/// `gb`'s training steps since the last call (its sample log), into `net`
/// by parameter sharing (§5.2): a unit first where the LLM inserted a
/// prototype, then the gradient step with the sample's weight. Stops at
/// the first error; the log is drained either way.
pub(crate) fn feed_net(gb: &mut GoalBabbling, net: &mut Oarbf) -> Result<(), OarbfError> {
    let mut err = None;
    gb.drain_sample_log(|x, q, w, inserted| {
        if err.is_some() {
            return;
        }
        let r = if inserted {
            net.add_unit(x, q).and_then(|_| net.train(x, q, w))
        } else {
            net.train(x, q, w)
        };
        if let Err(e) = r {
            err = Some(e);
        }
    });
    err.map_or(Ok(()), Err)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fk(q: &[f64]) -> Vec<f64> {
        let (a, b) = (q[0], q[0] + q[1]);
        vec![0.5 * a.cos() + 0.5 * b.cos(), 0.5 * a.sin() + 0.5 * b.sin()]
    }

    /// Parameter sharing: H = the LLM prototypes of all started branches.
    #[test]
    fn one_unit_per_prototype_across_branches() {
        let params = LearningParams {
            eta: 0.2,
            radius: 0.1,
            samples_per_epoch: 50,
            ..Default::default()
        };
        let up = vec![0.3, 1.2];
        let down = vec![0.3 + 1.2, -1.2];
        let homes = vec![
            ("up".to_string(), up.clone(), fk(&up)),
            ("down".to_string(), down.clone(), fk(&down)),
        ];
        let goals = vec![vec![0.6, 0.4], vec![0.3, 0.7], vec![0.7, 0.1]];
        let mut a = AssociativeGb::new(
            params,
            vec![[-3.0, 3.0], [-3.0, 3.0]],
            &homes,
            goals,
            &[[-1.0, 1.0], [-1.0, 1.0]],
            5.0,
            1,
        )
        .unwrap();
        // βq: Eq. 5.2 unless set before learning starts.
        assert_eq!(a.net().beta_q(), 5.0);
        a.set_beta_q(7.5).unwrap();
        assert_eq!(a.net().beta_q(), 7.5);
        let run = |a: &mut AssociativeGb, epochs: usize| {
            for _ in 0..epochs {
                loop {
                    let q = a.next_command().to_vec();
                    if a.observe(&fk(&q)).unwrap().epoch_done {
                        break;
                    }
                }
                let errs: Vec<f64> = a
                    .active_gb()
                    .goals()
                    .iter()
                    .map(|g| {
                        crate::support::stats::distance(&fk(&a.active_gb().estimate(g).unwrap()), g)
                    })
                    .collect();
                a.end_epoch(&errs).unwrap();
            }
        };
        run(&mut a, 10);
        assert!(a.set_beta_q(5.0).is_err(), "βq changed after learning");
        assert_eq!(a.net().units(), a.branches()[0].gb.llm().len());
        a.switch_to(1).unwrap();
        run(&mut a, 10);
        assert_eq!(
            a.net().units(),
            a.branches()[0].gb.llm().len() + a.branches()[1].gb.llm().len()
        );
        assert!(a.switch_to(2).is_err());
        // A branch added later: its home unit joins the net when it starts.
        let side = vec![1.0, 0.6];
        let units = a.net().units();
        let k = a.add_branch("side", &side, &fk(&side)).unwrap();
        assert_eq!((k, a.net().units()), (2, units));
        assert_eq!(a.find("side"), Some(2));
        assert!(matches!(
            a.add_branch("up", &side, &fk(&side)),
            Err(AssociativeError::Duplicate(_))
        ));
        a.switch_to(2).unwrap();
        assert_eq!((a.active(), a.net().units()), (2, units + 1));
        let before = a.epochs_total();
        run(&mut a, 1);
        assert_eq!(a.epochs_total(), before + 1);
    }
}
