//! The learning session the control loop drives: interest-driven Goal
//! Babbling (scheme 1 of SPEC §3.7, switchable parts per scenario), then at
//! every epoch end the goals of the learner's validation plan (every goal
//! under the thesis protocol, the stalest share under the lean one) and,
//! when due or asked for, the test goals, executed on the robot with
//! noise-free commands (counted, not trained on), then OEMR. Every
//! movement is counted by kind with its planned robot time. Demonstrated
//! goals get one noise-free try and a novelty verdict (§4.2); a novel one
//! starts the extrinsic phase (the learner's strategy, §4.1).
//!
//! With an associative learner (scenario `[oarbf]`), solution branches
//! change only at epoch ends: a scheduled branch (scenario `[[branches]]`,
//! each explored for its `epochs` before the next starts) or a client's
//! `set home`. A branch that does not exist yet first sends the arm to its
//! home posture (one noise-free command, not trained on) to observe x_home,
//! then starts exploring from there.
//!
//! No IPC here: the loop asks for the next command and reports what the
//! robot observed. The same sequence of learner calls as the offline runner
//! makes, so a lockstep run reproduces the runner's numbers.

use crate::learner::LearnError;
use crate::learner::Learner;
use babble::demos::strategy::DemoVerdict;
use babble::support::brief;
use babble::support::stats::distance as dist;
use babble::support::stats::rmse;
use babble::{BabbleError, GoalBabbling};
use babble_protocol::{mode, CURVE_COLUMNS};
use babble_robots::motion::{Ledger, MoveClock, MoveKind};
use std::collections::VecDeque;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Babble,
    /// The `k`-th goal of the epoch's validation plan.
    Validate(usize),
    Test(usize),
    Demo,
    /// The arm goes to a new branch's home posture to observe x_home.
    Home,
}

/// Why goal edits and demonstrations are refused with `[discovery]`.
pub const FIXED_GOALS: &str =
    "the goal set is fixed with branch discovery: edit the scenario's goals and start with a fresh state directory";

/// Most solution branches a daemon keeps.
pub const MAX_BRANCHES: usize = 16;
/// Two home postures closer than this in every joint (rad) are the same.
pub const SAME_HOME_RAD: f64 = 1e-3;

/// A branch of the scenario's schedule: explored for `epochs` of its own
/// before the next one starts (0: until a client switches).
#[derive(Debug, Clone, PartialEq)]
pub struct ScheduledBranch {
    pub name: String,
    pub home: Vec<f64>,
    pub epochs: u64,
}

/// A branch change waiting for the epoch end.
#[derive(Debug, Clone, PartialEq)]
enum HomeChange {
    Switch(usize),
    New { name: String, q: Vec<f64> },
}

/// Why a `set home` request was not taken.
#[derive(Debug, Clone, PartialEq)]
pub enum HomeRefused {
    /// The learner has no solution branches (no `[oarbf]`).
    Unavailable(String),
    Rejected(String),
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

/// What the arm pays for and when the test goals run: the scenario's
/// timing (velocity limits, shortest motion, settle time) and its
/// `test_every_epochs` (None: only on request).
#[derive(Debug, Clone, PartialEq)]
pub struct Pace {
    pub clock: MoveClock,
    pub test_every: Option<u64>,
}

pub struct Session {
    pub learner: Learner,
    test: Vec<Vec<f64>>,
    pace: Pace,
    /// Every movement the arm made by kind, with its robot time.
    pub ledger: Ledger,
    /// A client asked for the test goals at the end of this epoch.
    test_requested: bool,
    /// The epoch whose end last ran the test goals (0: never).
    pub test_epoch: u64,
    /// The goals validated at this epoch end (indices into the goals).
    plan: Vec<usize>,
    schedule: Vec<ScheduledBranch>,
    pending_home: Option<HomeChange>,
    /// What happened to the branches, in full (for the log) and brief (for
    /// status), drained by [`Session::take_branch_events`].
    branch_events: Vec<(String, String)>,
    phase: Phase,
    val_errors: Vec<f64>,
    test_errors: Vec<f64>,
    pub val_rmse_m: f64,
    pub test_rmse_m: f64,
    /// (epoch, validation RMSE m, test RMSE m (NaN where the test goals
    /// did not run), movements, robot time s) at every epoch end since
    /// start.
    pub curve: Vec<[f64; CURVE_COLUMNS]>,
    demos: VecDeque<DemoTry>,
    current_demo: Option<DemoTry>,
    command: Vec<f64>,
    command_mode: u32,
    /// With branch discovery: goals not reached, and the reach report in
    /// one line (empty otherwise).
    pub unreached: u32,
    pub reach: String,
}

impl Session {
    pub fn new(
        learner: Learner,
        test: Vec<Vec<f64>>,
        schedule: Vec<ScheduledBranch>,
        pace: Pace,
    ) -> Self {
        let m = learner.gb().llm().output_dim();
        Session {
            learner,
            test,
            pace,
            ledger: Ledger::default(),
            test_requested: false,
            test_epoch: 0,
            plan: Vec::new(),
            schedule,
            pending_home: None,
            branch_events: Vec::new(),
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
            unreached: 0,
            reach: String::new(),
        }
    }

    /// Runs the test goals at the end of the current epoch (a client's
    /// `test`); logged, so that a replay takes the same turns.
    pub fn request_test(&mut self) {
        self.test_requested = !self.test.is_empty();
    }

    pub fn has_test_goals(&self) -> bool {
        !self.test.is_empty()
    }

    /// Whether the test goals run at the end of the epoch under way.
    fn test_due(&self) -> bool {
        let ending = self.learner.epoch() + 1;
        !self.test.is_empty()
            && (self.test_requested
                || self
                    .pace
                    .test_every
                    .is_some_and(|n| ending.is_multiple_of(n)))
    }

    /// Movement counts and robot time restored from the log (the state at
    /// the snapshot the log continues); `at`: where the arm was last sent.
    pub fn restore_ledger(&mut self, ledger: Ledger, at: &[f64]) {
        self.ledger = ledger;
        self.pace.clock.place(at);
    }

    /// Where the arm was last sent (rad), for [`restore_ledger`](Self::restore_ledger).
    pub fn clock_at(&self) -> &[f64] {
        self.pace.clock.at()
    }

    /// The command under way and its kind, for an unsettled try: log it
    /// first, then count it with [`count_try`](Self::count_try) (kind and
    /// robot time: the arm moved), as a replay of the log does. It is not
    /// learned from.
    pub fn unsettled(&self) -> (MoveKind, Vec<f64>) {
        (self.move_kind(), self.command.clone())
    }

    /// Counts one movement of `kind` to `q` (rad) that taught nothing.
    pub fn count_try(&mut self, kind: MoveKind, q: &[f64]) {
        let t = self.pace.clock.move_to(q);
        self.ledger.add(kind, t);
    }

    /// What the movement under way is for.
    fn move_kind(&self) -> MoveKind {
        match self.phase {
            Phase::Babble if self.gb().pending_is_evaluation() => MoveKind::Check,
            Phase::Babble => MoveKind::Training,
            Phase::Validate(_) => MoveKind::Validation,
            Phase::Test(_) => MoveKind::Test,
            Phase::Demo => MoveKind::Demo,
            Phase::Home => MoveKind::Home,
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
        self.at_safe_point()
            && self.demos.is_empty()
            && self.current_demo.is_none()
            && self.pending_home.is_none()
    }

    /// Adds a training goal (m). Refused with branch discovery: every
    /// branch holds the same goal set.
    pub fn add_goal(&mut self, x: &[f64]) -> Result<usize, BabbleError> {
        self.fixed_goals()?;
        self.gb_mut().add_goal(x)
    }

    /// Removes training goal `i`; refused with branch discovery.
    pub fn remove_goal(&mut self, i: usize) -> Result<(), BabbleError> {
        self.fixed_goals()?;
        self.gb_mut().remove_goal(i)
    }

    /// Refuses goal-set changes (and demonstrations) with branch discovery.
    /// The reason travels in a `Text` (TEXT_LEN bytes).
    pub fn fixed_goals(&self) -> Result<(), BabbleError> {
        if self.learner.branching().is_some() {
            return Err(BabbleError::Setup(FIXED_GOALS.into()));
        }
        Ok(())
    }

    /// The exploring learner (the active branch's).
    pub fn gb(&self) -> &GoalBabbling {
        self.learner.gb()
    }

    pub fn gb_mut(&mut self) -> &mut GoalBabbling {
        self.learner.gb_mut()
    }

    pub fn has_branch_events(&self) -> bool {
        !self.branch_events.is_empty()
    }

    /// Branch events since the last call.
    pub fn take_branch_events(&mut self) -> Vec<(String, String)> {
        std::mem::take(&mut self.branch_events)
    }

    /// `set home` (§5.3): start or switch to the solution branch of home
    /// posture `q` (rad, within the joint limits: validated). A `name` of an
    /// existing branch picks it (its home must be `q`); an empty name picks
    /// the branch whose home is `q`; otherwise a new branch starts, named
    /// `name` or `home-K`. The change happens at the end of the current
    /// epoch; a later request replaces a pending one. Returns what will
    /// happen, for the operator.
    pub fn request_home(&mut self, name: &str, q: &[f64]) -> Result<String, HomeRefused> {
        let epoch = self.learner.epoch() + 1;
        if self.learner.branching().is_some() {
            return Err(HomeRefused::Unavailable(
                "this learner opens its branches itself ([discovery]); home postures are not set by hand".into(),
            ));
        }
        let Some(a) = self.learner.assoc() else {
            return Err(HomeRefused::Unavailable(
                "one solution branch only: several need a scenario with [oarbf] (and a fresh state directory)".into(),
            ));
        };
        let same = |h: &[f64]| {
            h.len() == q.len() && h.iter().zip(q).all(|(a, b)| (a - b).abs() <= SAME_HOME_RAD)
        };
        let found = if name.is_empty() {
            a.branches().iter().position(|b| same(&b.q_home))
        } else {
            a.find(name)
        };
        let change = match found {
            Some(b) => {
                let br = &a.branches()[b];
                if !same(&br.q_home) {
                    return Err(HomeRefused::Rejected(format!(
                        "branch {:?} has another home posture (babblectl home list); pick another name",
                        br.name
                    )));
                }
                HomeChange::Switch(b)
            }
            None => {
                if a.branches().len() >= MAX_BRANCHES {
                    return Err(HomeRefused::Rejected(format!(
                        "{MAX_BRANCHES} branches exist already (the most a daemon keeps); switch to one of them"
                    )));
                }
                let name = if name.is_empty() {
                    (a.branches().len()..)
                        .map(|k| format!("home-{k}"))
                        .find(|n| a.find(n).is_none())
                        .expect("some name is free")
                } else {
                    name.to_string()
                };
                HomeChange::New {
                    name,
                    q: q.to_vec(),
                }
            }
        };
        let reason = match &change {
            HomeChange::Switch(b) => {
                home_reason(*b, &a.branches()[*b].name, *b == a.active(), false, epoch)
            }
            HomeChange::New { name, .. } => {
                home_reason(a.branches().len(), name, false, true, epoch)
            }
        };
        self.pending_home = match change {
            HomeChange::Switch(b) if b == a.active() => None,
            c => Some(c),
        };
        Ok(reason)
    }

    /// The schedule's next branch, once the active one has explored its
    /// epochs and the next has not started.
    fn scheduled_change(&self) -> Option<HomeChange> {
        let a = self.learner.assoc()?;
        let active = &a.branches()[a.active()];
        let k = self.schedule.iter().position(|s| s.name == active.name)?;
        let (cur, next) = (&self.schedule[k], self.schedule.get(k + 1)?);
        (cur.epochs > 0 && active.gb.epoch() >= cur.epochs && a.find(&next.name).is_none()).then(
            || HomeChange::New {
                name: next.name.clone(),
                q: next.home.clone(),
            },
        )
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
        if self.phase == Phase::Babble && !self.gb().pending_is_evaluation() {
            if let Some(d) = self.demos.pop_front() {
                self.phase = Phase::Demo;
                self.command = self
                    .gb()
                    .estimate(&d.goal)
                    .expect("demo goals are validated");
                self.current_demo = Some(d);
                self.command_mode = mode::EXPLOIT;
                return (&self.command, self.command_mode);
            }
        }
        match self.phase {
            Phase::Babble => {
                let q = self.learner.next_command();
                self.command.copy_from_slice(q);
                self.command_mode = if self.gb().pending_is_evaluation() {
                    mode::EXPLOIT
                } else {
                    mode::SAMPLE
                };
            }
            Phase::Validate(k) => {
                let g = self.gb().goals()[self.plan[k]].clone();
                self.command = self.gb().estimate(&g).expect("goals are validated");
                self.command_mode = mode::EXPLOIT;
            }
            Phase::Test(i) => {
                self.command = self
                    .learner
                    .estimate(&self.test[i])
                    .expect("goals are validated");
                self.command_mode = mode::EXPLOIT;
            }
            Phase::Home => {
                if let Some(HomeChange::New { q, .. }) = &self.pending_home {
                    self.command.copy_from_slice(q);
                }
                self.command_mode = mode::EXPLOIT;
            }
            Phase::Demo => {}
        }
        (&self.command, self.command_mode)
    }

    /// What the robot observed (metres) after the last command.
    pub fn observe(&mut self, x: &[f64]) -> Result<Option<Event>, LearnError> {
        let t = self.pace.clock.move_to(&self.command);
        self.ledger.add(self.move_kind(), t);
        match self.phase {
            Phase::Babble => {
                if self.learner.observe(x)?.epoch_done {
                    self.learner.validation_plan(&mut self.plan);
                    self.val_errors.clear();
                    self.val_errors.resize(self.gb().goals().len(), f64::NAN);
                    self.test_errors.clear();
                    return self.validated(0);
                }
                Ok(None)
            }
            Phase::Validate(k) => {
                let g = self.plan[k];
                self.val_errors[g] = dist(x, &self.gb().goals()[g]);
                self.learner.observed(&self.command, x);
                self.validated(k + 1)
            }
            Phase::Test(i) => {
                self.test_errors.push(dist(x, &self.test[i]));
                self.learner.observed(&self.command, x);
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
                self.learner.observed(&self.command, x);
                let verdict = self.gb_mut().judge_demo(&d.goal, error_m)?;
                Ok(Some(Event::Demo {
                    id: d.id,
                    goal: d.goal,
                    verdict,
                }))
            }
            Phase::Home => {
                self.phase = Phase::Babble;
                let Some(HomeChange::New { name, q }) = self.pending_home.take() else {
                    unreachable!("the home phase serves a new branch")
                };
                let a = self.learner.assoc_mut().expect("branches are associative");
                let b = a.add_branch(&name, &q, x)?;
                a.switch_to(b)?;
                self.branch_events.push((
                    format!(
                        "branch {b} ({name:?}) started at home posture {q:?} rad, x_home {x:?} m"
                    ),
                    format!("branch {b} ({name:?}) started at x_home {}", brief::pos(x)),
                ));
                Ok(None)
            }
        }
    }

    /// `k` goals of the plan are validated: the next, else the test goals
    /// if due, else the epoch ends.
    fn validated(&mut self, k: usize) -> Result<Option<Event>, LearnError> {
        if k < self.plan.len() {
            self.phase = Phase::Validate(k);
            Ok(None)
        } else if self.test_due() {
            self.phase = Phase::Test(0);
            Ok(None)
        } else {
            self.finish_epoch()
        }
    }

    fn finish_epoch(&mut self) -> Result<Option<Event>, LearnError> {
        self.learner.end_epoch(&self.val_errors)?;
        self.val_rmse_m = self.learner.val_rmse();
        if let Learner::Branching(b) = &mut self.learner {
            for ev in b.take_events() {
                self.branch_events.push((ev.to_string(), ev.brief()));
            }
            let report = b.reach_report();
            self.unreached = report.iter().filter(|r| !r.reached).count() as u32;
            self.reach = babble::discovery::branches::reach_summary(
                &report,
                b.branch_params().reach_m,
                babble_protocol::TEXT_LEN,
            );
        }
        // The test RMSE stays the latest measured; the curve has it at the
        // epochs that measured it (NaN elsewhere).
        let tested = !self.test_errors.is_empty();
        if tested {
            self.test_rmse_m = rmse(&self.test_errors);
            self.test_epoch = self.learner.epoch();
            self.test_requested = false;
        }
        let test_now = if tested { self.test_rmse_m } else { f64::NAN };
        self.curve.push([
            self.learner.epoch() as f64,
            self.val_rmse_m,
            test_now,
            self.ledger.total() as f64,
            self.ledger.robot_time_s,
        ]);
        self.phase = Phase::Babble;
        if self.pending_home.is_none() {
            self.pending_home = self.scheduled_change();
        }
        match self.pending_home.clone() {
            Some(HomeChange::Switch(b)) => {
                self.pending_home = None;
                let a = self.learner.assoc_mut().expect("branches are associative");
                a.switch_to(b)?;
                let line = format!("switched to branch {b} ({:?})", a.branches()[b].name);
                self.branch_events.push((line.clone(), line));
            }
            Some(HomeChange::New { .. }) => self.phase = Phase::Home,
            None => {}
        }
        Ok(Some(Event::Epoch {
            epoch: self.learner.epoch(),
            samples: self.learner.samples(),
            val_rmse_m: self.val_rmse_m,
            test_rmse_m: test_now,
        }))
    }
}

/// What `set home` will do, for the operator: branch `b` named `name`
/// explores already (`active`), is switched to, or is `new`, at the end of
/// `epoch`.
pub fn home_reason(b: usize, name: &str, active: bool, new: bool, epoch: u64) -> String {
    if new {
        format!("new branch {b} ({name:?}): at the end of epoch {epoch} the arm goes to its home posture, then explores from it")
    } else if active {
        format!("branch {b} ({name:?}) explores already")
    } else {
        format!("switching to branch {b} ({name:?}) at the end of epoch {epoch}")
    }
}
