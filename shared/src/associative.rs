//! Associative Goal Babbling (thesis §5.2–5.3, SPEC §3.6): several solution
//! branches — one Goal-Babbling learner (one LLM) per home posture — all
//! feeding one OARBF through parameter sharing. Only the active branch
//! explores; switching the home posture starts or resumes another branch.
//! Units: metres, radians.

use crate::babbling::{BabbleError, GoalBabbling, Limits, StepOutcome};
use crate::oarbf::{Oarbf, OarbfError};
use crate::params::LearningParams;
use crate::rng::Rng;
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
        let mut branches = Vec::with_capacity(homes.len());
        for (k, (name, q, x)) in homes.iter().enumerate() {
            let s = Rng::derive(seed, &[k as u64]).next_u64();
            let (mut gb, _) =
                GoalBabbling::new(params.clone(), limits.clone(), q, x, goals.clone(), s)?;
            gb.set_sample_log(true);
            branches.push(Branch {
                name: name.clone(),
                q_home: q.clone(),
                x_home: x.clone(),
                gb,
                started: k == 0,
            });
        }
        Ok(AssociativeGb {
            branches,
            active: 0,
            net,
        })
    }

    pub fn net(&self) -> &Oarbf {
        &self.net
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
        let net = &mut self.net;
        let mut err = None;
        self.branches[self.active]
            .gb
            .drain_sample_log(|x, q, w, inserted| {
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
        match err {
            Some(e) => Err(e.into()),
            None => Ok(()),
        }
    }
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
                    .map(|g| crate::stats::distance(&fk(&a.active_gb().estimate(g).unwrap()), g))
                    .collect();
                a.end_epoch(&errs).unwrap();
            }
        };
        run(&mut a, 10);
        assert_eq!(a.net().units(), a.branches()[0].gb.llm().len());
        a.switch_to(1).unwrap();
        run(&mut a, 10);
        assert_eq!(
            a.net().units(),
            a.branches()[0].gb.llm().len() + a.branches()[1].gb.llm().len()
        );
        assert!(a.switch_to(2).is_err());
    }
}
