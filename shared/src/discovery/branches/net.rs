//! One OARBF fed by every branch the learner opens.

use super::BranchingGb;
use super::DiscoveryError;
use crate::goal_babbling::learner::BabbleError;
use crate::oarbf::Oarbf;

impl BranchingGb {
    /// One OARBF fed by every branch (SPEC §3.6, Appendix .4): the net gets
    /// its first unit at branch 0's home (x_home, q_home), a unit whenever
    /// any branch's LLM inserts a prototype (parameter sharing, §5.2) or a
    /// branch is opened (at its home), and a gradient step on every
    /// training sample and OEMR replay of the exploring branch. Task bounds
    /// in metres; βq = Eq. 5.2's (n/m)·βx unless given. Only before the
    /// first sample.
    pub fn attach_net(
        &mut self,
        task_bounds: &[[f64; 2]],
        beta_x: f64,
        beta_q: Option<f64>,
    ) -> Result<(), DiscoveryError> {
        if self.samples() > 0 || self.branches.len() > 1 {
            return Err(BabbleError::Setup(
                "the OARBF can only be attached before the learner has learned anything".into(),
            )
            .into());
        }
        let (q, x) = self.home(0);
        let mut net = Oarbf::new(task_bounds, &self.limits, x, q, beta_x, self.params.eta)?;
        if let Some(b) = beta_q {
            net.set_beta_q(b)?;
        }
        self.restore_net(net);
        Ok(())
    }

    /// Puts back the net of a saved learner (see [`net`](Self::net)).
    pub fn restore_net(&mut self, net: Oarbf) {
        for b in &mut self.branches {
            b.gb.set_sample_log(true);
            if let Some(s) = b.snapshot.as_mut() {
                s.0.set_sample_log(true);
            }
        }
        self.net = Some(Box::new(net));
    }

    /// The OARBF all branches feed, if one is attached.
    pub fn net(&self) -> Option<&Oarbf> {
        self.net.as_deref()
    }

    /// The exploring branch's training steps since the last call, into the
    /// net (a unit first where its LLM inserted a prototype).
    pub(super) fn feed_net(&mut self) -> Result<(), DiscoveryError> {
        let Some(net) = self.net.as_deref_mut() else {
            return Ok(());
        };
        Ok(crate::oarbf::associative::feed_net(
            &mut self.branches[self.active].gb,
            net,
        )?)
    }
}
