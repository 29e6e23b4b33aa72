//! Where every random stream of a run comes from. The offline runner, the
//! daemon and the simulated robot all derive their seeds here, for every
//! kind of learner, so run 0 of `babble-sim experiment` and a fresh
//! `babbled` on the same scenario start their learners from the same seed.

use crate::goal_babbling::selection::Signal;
use crate::support::rng::Rng;

/// Seed of one (signal, run) of a scenario: it depends on the scenario's
/// `seed`, the signal and the run index only, so adding signals to a command
/// does not change the others' runs. The daemon is run 0 of its scenario's
/// `learning.signal`.
pub fn run(scenario_seed: u64, signal: Signal, run: usize) -> u64 {
    let sig = Signal::ALL.iter().position(|&s| s == signal).unwrap() as u64;
    Rng::derive(scenario_seed, &[sig, run as u64]).next_u64()
}

/// Seed of solution branch `k` of an associative learner whose run seed is
/// `run_seed` (§5.2: each branch is a Goal Babbling learner of its own).
pub fn branch(run_seed: u64, k: usize) -> u64 {
    Rng::derive(run_seed, &[k as u64]).next_u64()
}

/// The offline runner's observation noise of one run.
pub fn observation(run_seed: u64) -> Rng {
    Rng::derive(run_seed, &[0x0B5])
}

/// The offline ARBF baseline's k-means start of one run (Table 5.3.1).
pub fn arbf_baseline(run_seed: u64) -> u64 {
    Rng::derive(run_seed, &[0xA4BF]).next_u64()
}

/// The simulated robot's observation noise (`babble-sim serve`). It serves
/// whatever daemon connects, so it derives from the scenario's seed alone.
pub fn sim_noise(scenario_seed: u64) -> Rng {
    Rng::derive(scenario_seed, &[0x51])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The derivations are part of what a recorded result means: a change
    /// here moves every table. These values pin them.
    #[test]
    fn derivations_are_pinned() {
        assert_eq!(run(1, Signal::Interest, 0), run(1, Signal::Interest, 0));
        let pinned = [
            run(1, Signal::Random, 0),
            run(1, Signal::Interest, 3),
            branch(42, 1),
            arbf_baseline(42),
            observation(42).next_u64(),
            sim_noise(1).next_u64(),
        ];
        assert_eq!(pinned, PINNED, "{pinned:#x?}");
    }

    const PINNED: [u64; 6] = [
        0x4a6c_792c_f755_5fbb,
        0x4252_fd26_4527_6025,
        0x88c8_85d0_f86b_2a2f,
        0x1f2b_85d9_b76e_ca94,
        0x5565_e4d6_a3ca_b3dd,
        0xe1f3_b50e_54ab_4d2e,
    ];
}
