//! The learning session the control loop drives: interest-driven Goal
//! Babbling (scheme 1 of SPEC §3.7, switchable parts per scenario), then at
//! every epoch end the validation and test goals executed on the robot with
//! noise-free commands (counted, not trained on), then OEMR. Demonstrated
//! goals get one noise-free try and a novelty verdict (§4.2); a novel one
//! starts the extrinsic phase (the learner's strategy, §4.1).
//!
//! No IPC here: the loop asks for the next command and reports what the
//! robot observed. The same sequence of learner calls as the offline runner
//! makes, so a lockstep run reproduces the runner's numbers.

use babble::protocol::mode;
use babble::stats::distance as dist;
use babble::stats::rmse;
use babble::strategy::DemoVerdict;
use babble::{BabbleError, GoalBabbling};
use std::collections::VecDeque;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Babble,
    Validate(usize),
    Test(usize),
    Demo,
}

/// A demonstrated goal waiting for its try; `id` identifies the request.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoTry {
    pub id: u64,
    pub goal: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    Epoch {
        epoch: u64,
        samples: u64,
        val_rmse_m: f64,
        test_rmse_m: f64,
    },
    Demo {
        id: u64,
        goal: Vec<f64>,
        verdict: DemoVerdict,
    },
}

pub struct Session {
    pub gb: GoalBabbling,
    test: Vec<Vec<f64>>,
    phase: Phase,
    val_errors: Vec<f64>,
    test_errors: Vec<f64>,
    pub val_rmse_m: f64,
    pub test_rmse_m: f64,
    /// (epoch, validation RMSE, test RMSE) of every epoch since start (m).
    pub curve: Vec<[f64; 3]>,
    demos: VecDeque<DemoTry>,
    current_demo: Option<DemoTry>,
    command: Vec<f64>,
    command_mode: u32,
}

impl Session {
    pub fn new(gb: GoalBabbling, test: Vec<Vec<f64>>) -> Self {
        let m = gb.llm().output_dim();
        Session {
            gb,
            test,
            phase: Phase::Babble,
            val_errors: Vec::new(),
            test_errors: Vec::new(),
            val_rmse_m: f64::NAN,
            test_rmse_m: f64::NAN,
            curve: Vec::new(),
            demos: VecDeque::new(),
            current_demo: None,
            command: vec![0.0; m],
            command_mode: mode::SAMPLE,
        }
    }

    /// Queues a demonstrated goal (already validated) for its noise-free try.
    pub fn demo(&mut self, d: DemoTry) {
        self.demos.push_back(d);
    }

    /// Whether the learner state is at a clean point to checkpoint (no
    /// command outstanding, not inside an epoch-end validation).
    pub fn at_safe_point(&self) -> bool {
        self.phase == Phase::Babble
    }

    /// Whether the learner alone is the whole session state, so that a
    /// snapshot of it plus the log after it reproduce the session: a safe
    /// point with no demonstration queued or under way.
    pub fn can_snapshot(&self) -> bool {
        self.at_safe_point() && self.demos.is_empty() && self.current_demo.is_none()
    }

    /// Demonstrations queued or under way.
    pub fn pending_demos(&self) -> usize {
        self.demos.len() + usize::from(self.current_demo.is_some())
    }

    /// The last command handed out by `next_command` (rad).
    pub fn last_command(&self) -> &[f64] {
        &self.command
    }

    /// The next command (radians) and what it is for (`protocol::mode`).
    pub fn next_command(&mut self) -> (&[f64], u32) {
        if self.phase == Phase::Babble && !self.gb.pending_is_evaluation() {
            if let Some(d) = self.demos.pop_front() {
                self.phase = Phase::Demo;
                self.command = self.gb.estimate(&d.goal).expect("demo goals are validated");
                self.current_demo = Some(d);
                self.command_mode = mode::EXPLOIT;
                return (&self.command, self.command_mode);
            }
        }
        match self.phase {
            Phase::Babble => {
                let q = self.gb.next_command();
                self.command.copy_from_slice(q);
                self.command_mode = if self.gb.pending_is_evaluation() {
                    mode::EXPLOIT
                } else {
                    mode::SAMPLE
                };
            }
            Phase::Validate(i) => {
                let g = self.gb.goals()[i].clone();
                self.command = self.gb.estimate(&g).expect("goals are validated");
                self.command_mode = mode::EXPLOIT;
            }
            Phase::Test(i) => {
                self.command = self
                    .gb
                    .estimate(&self.test[i])
                    .expect("goals are validated");
                self.command_mode = mode::EXPLOIT;
            }
            Phase::Demo => {}
        }
        (&self.command, self.command_mode)
    }

    /// What the robot observed (metres) after the last command.
    pub fn observe(&mut self, x: &[f64]) -> Result<Option<Event>, BabbleError> {
        match self.phase {
            Phase::Babble => {
                if self.gb.observe(x)?.epoch_done {
                    self.val_errors.clear();
                    self.test_errors.clear();
                    self.phase = Phase::Validate(0);
                }
                Ok(None)
            }
            Phase::Validate(i) => {
                self.val_errors.push(dist(x, &self.gb.goals()[i]));
                if i + 1 < self.gb.goals().len() {
                    self.phase = Phase::Validate(i + 1);
                    Ok(None)
                } else if !self.test.is_empty() {
                    self.phase = Phase::Test(0);
                    Ok(None)
                } else {
                    self.finish_epoch()
                }
            }
            Phase::Test(i) => {
                self.test_errors.push(dist(x, &self.test[i]));
                if i + 1 < self.test.len() {
                    self.phase = Phase::Test(i + 1);
                    Ok(None)
                } else {
                    self.finish_epoch()
                }
            }
            Phase::Demo => {
                self.phase = Phase::Babble;
                let d = self.current_demo.take().expect("a demo try was under way");
                let error_m = dist(x, &d.goal);
                let verdict = self.gb.judge_demo(&d.goal, error_m)?;
                Ok(Some(Event::Demo {
                    id: d.id,
                    goal: d.goal,
                    verdict,
                }))
            }
        }
    }

    fn finish_epoch(&mut self) -> Result<Option<Event>, BabbleError> {
        self.gb.end_epoch(&self.val_errors)?;
        self.val_rmse_m = rmse(&self.val_errors);
        self.test_rmse_m = if self.test_errors.is_empty() {
            f64::NAN
        } else {
            rmse(&self.test_errors)
        };
        self.curve
            .push([self.gb.epoch() as f64, self.val_rmse_m, self.test_rmse_m]);
        self.phase = Phase::Babble;
        Ok(Some(Event::Epoch {
            epoch: self.gb.epoch(),
            samples: self.gb.samples(),
            val_rmse_m: self.val_rmse_m,
            test_rmse_m: self.test_rmse_m,
        }))
    }
}
