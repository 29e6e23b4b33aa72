//! What a movement costs the robot: the trajectory rule babbled's
//! real-time loop plans every move with, and a ledger of movements by kind
//! with the robot time they took. The offline runner times its moves with
//! the same rule, so its figures are what the arm would pay.

use serde::Serialize;

/// The share of the joint velocity limits a trajectory is planned for: its
/// peak velocity is `PLAN_VELOCITY_SHARE · v_max`. The rest is headroom for
/// timing jitter (a late cycle's set-point covers more than one period, and
/// the robot side compares successive set-points on its own clock).
pub const PLAN_VELOCITY_SHARE: f64 = 0.75;

/// babbled's default dwell: a move counts as settled once every joint has
/// stayed within tolerance of its target this long (s).
pub const DEFAULT_SETTLE_S: f64 = 0.05;

/// Duration (s) of the quintic from `from` to `to` (rad): the longest over
/// the joints of 1.875·|Δq_j| / (PLAN_VELOCITY_SHARE·v_j) (the quintic's
/// peak velocity is 1.875·Δq/T), at least `min_s` (scenario
/// `robot.motion_time_s`). `v`: velocity limits (rad/s).
pub fn motion_s(from: &[f64], to: &[f64], v: &[f64], min_s: f64) -> f64 {
    from.iter()
        .zip(to)
        .zip(v)
        .map(|((a, b), v)| 1.875 * (b - a).abs() / (PLAN_VELOCITY_SHARE * v))
        .fold(0.0, f64::max)
        .max(min_s)
}

/// What a movement was for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MoveKind {
    /// An exploratory sample (trained on).
    Training = 0,
    /// The noise-free Ĝ(gᵢ) after a trial (`trial_error = "performance"`).
    Check = 1,
    /// A noise-free validation of a training goal at an epoch end.
    Validation = 2,
    /// A noise-free try of a test goal.
    Test = 3,
    /// To a branch's home posture.
    Home = 4,
    /// A demonstrated goal's noise-free try.
    Demo = 5,
}

/// Every kind, in the order of [`Ledger::counts`].
pub const MOVE_KINDS: [MoveKind; 6] = [
    MoveKind::Training,
    MoveKind::Check,
    MoveKind::Validation,
    MoveKind::Test,
    MoveKind::Home,
    MoveKind::Demo,
];

impl MoveKind {
    /// The kind at `i` in [`MOVE_KINDS`] (as logged), if any.
    pub fn from_index(i: u32) -> Option<MoveKind> {
        MOVE_KINDS.get(i as usize).copied()
    }
    pub fn name(self) -> &'static str {
        match self {
            MoveKind::Training => "training",
            MoveKind::Check => "check",
            MoveKind::Validation => "validation",
            MoveKind::Test => "test",
            MoveKind::Home => "home",
            MoveKind::Demo => "demo",
        }
    }
}

/// Movements by kind and the robot time they took.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Ledger {
    /// Per [`MOVE_KINDS`] entry.
    pub counts: [u64; 6],
    /// Robot time of all of them (s): motion plus settle.
    pub robot_time_s: f64,
}

impl Ledger {
    pub fn add(&mut self, kind: MoveKind, seconds: f64) {
        self.counts[kind as usize] += 1;
        self.robot_time_s += seconds;
    }
    /// Movements of every kind.
    pub fn total(&self) -> u64 {
        self.counts.iter().sum()
    }
    pub fn of(&self, kind: MoveKind) -> u64 {
        self.counts[kind as usize]
    }
}

/// The timing of one arm: its velocity limits (rad/s), shortest motion
/// (s) and settle time (s), and where it was last sent.
#[derive(Debug, Clone, PartialEq)]
pub struct MoveClock {
    v: Vec<f64>,
    min_s: f64,
    settle_s: f64,
    at: Vec<f64>,
}

impl MoveClock {
    /// An arm standing at `start` (rad).
    pub fn new(v: &[f64], min_s: f64, settle_s: f64, start: &[f64]) -> Self {
        MoveClock {
            v: v.to_vec(),
            min_s,
            settle_s,
            at: start.to_vec(),
        }
    }
    /// Where the arm was last sent (rad).
    pub fn at(&self) -> &[f64] {
        &self.at
    }
    /// The arm is at `q` (rad) without a counted move (restored state).
    pub fn place(&mut self, q: &[f64]) {
        self.at.clear();
        self.at.extend_from_slice(q);
    }
    /// Robot time (s) of the move from where the arm is to `q`, which it
    /// is at afterwards.
    pub fn move_to(&mut self, q: &[f64]) -> f64 {
        let t = motion_s(&self.at, q, &self.v, self.min_s) + self.settle_s;
        self.at.copy_from_slice(q);
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_slowest_joint_sets_the_duration() {
        // Joint 1 moves 0.75 rad at 1 rad/s planned at 0.75: 1.875 s.
        let t = motion_s(&[0.0, 0.0], &[0.1, 0.75], &[1.0, 1.0], 0.0);
        assert!((t - 1.875).abs() < 1e-12, "{t}");
        assert_eq!(motion_s(&[0.0], &[0.0], &[1.0], 0.3), 0.3);
    }

    #[test]
    fn the_clock_adds_settle_time_and_follows_the_arm() {
        let mut c = MoveClock::new(&[1.0], 0.0, 0.05, &[0.0]);
        let t1 = c.move_to(&[0.75]);
        assert!((t1 - 1.925).abs() < 1e-12);
        // Standing still costs the settle time only.
        assert!((c.move_to(&[0.75]) - 0.05).abs() < 1e-12);
        let mut l = Ledger::default();
        l.add(MoveKind::Training, t1);
        l.add(MoveKind::Validation, 0.05);
        assert_eq!((l.total(), l.of(MoveKind::Validation)), (2, 1));
        assert!((l.robot_time_s - 1.975).abs() < 1e-12);
    }
}
