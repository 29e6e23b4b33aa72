//! Revisions: which state of a learned model a value is, so that a reader
//! holding a copy can tell, without comparing the contents, whether the
//! model changed since.

use std::sync::atomic::{AtomicU64, Ordering};

/// A process-wide number, new at every change of the model that holds it
/// and kept by a clone. Two values with the same revision hold the same
/// contents: a copy of an earlier state (a snapshot return) keeps that
/// state's revision, and every change draws a number no value had before.
/// A loaded model gets a new one (revisions are not saved).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Revision(u64);

static NEXT: AtomicU64 = AtomicU64::new(1);

impl Revision {
    /// A revision no value had before.
    pub fn fresh() -> Self {
        Revision(NEXT.fetch_add(1, Ordering::Relaxed))
    }

    /// Marks a change: `self` becomes a revision no value had before.
    pub fn bump(&mut self) {
        *self = Self::fresh();
    }
}

impl Default for Revision {
    fn default() -> Self {
        Self::fresh()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_clone_keeps_its_revision_and_a_change_draws_a_new_one() {
        let mut a = Revision::fresh();
        let b = a;
        assert_eq!(a, b);
        a.bump();
        assert_ne!(a, b);
        let c = Revision::default();
        assert_ne!(c, a);
        assert_ne!(c, b);
    }
}
