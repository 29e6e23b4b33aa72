//! Online Associative RBF network (thesis §5.1–5.2, Eq. 5.1–5.5) with the
//! parameter-sharing technique: the net has no clustering of its own; a unit
//! is added exactly when an LLM inserts a prototype.
//!
//! The net is autoassociative over z = [x, q], each coordinate normalised to
//! [−1, 1] from the task bounds (metres) and joint limits (radians). Queries
//! run the output-feedback loop of Fig. 5.1.2 and allocate nothing once a
//! [`Query`] has been sized for the net.
//!
//! - `params`: the query settings and outcome;
//! - `simd`: the loops over the units (Eq. 5.1 activations, the output
//!   layer) and their run-time dispatch to AVX-512, AVX2 or portable code;
//! - `train`: unit insertion by parameter sharing and the gradient step;
//! - `query`: the feedback-loop IK and FK queries;
//! - [`associative`]: solution branches, one chapter-3 learner each, all
//!   feeding one net (§5.2–5.3);
//! - [`arbf`]: the offline ARBF baseline the thesis compares with (§5.4).
//!
//! Builds on [`crate::goal_babbling`]: the net learns from what its
//! learners insert and sample; the learners know nothing of it.

pub mod arbf;
pub mod associative;
mod params;
mod query;
mod simd;
mod train;

pub use params::{QueryOutcome, QueryParams};
pub use query::{Query, FK_SEARCH_EVALS};
pub use simd::{isa_name, set_portable_only};

use crate::support::revision::Revision;
use serde::{Deserialize, Serialize};
use thiserror::Error;

#[derive(Debug, Error, PartialEq)]
pub enum OarbfError {
    #[error("{what} has {got} values, expected {expected}")]
    Dimension {
        what: &'static str,
        got: usize,
        expected: usize,
    },
    #[error("{what} is not finite: {values:?}")]
    NonFinite {
        what: &'static str,
        values: Vec<f64>,
    },
    #[error("invalid OARBF setup: {0}")]
    Setup(String),
}

/// Activations below e^−CUTOFF of the largest are exactly zero.
const CUTOFF: f64 = 30.0;

/// Eq. 5.2: βq = (n/m)·βx for n task and m joint coordinates.
pub fn eq_5_2_beta_q(n: usize, m: usize, beta_x: f64) -> f64 {
    n as f64 / m as f64 * beta_x
}

/// The net. `==` compares what it learned (dimensions, spreads, bounds,
/// units), not its scratch buffers or its revision.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Oarbf {
    pub(super) n: usize,
    pub(super) m: usize,
    pub(super) beta_x: f64,
    pub(super) beta_q: f64,
    pub(super) eta: f64,
    /// Per coordinate of z: low and high bound (metres, then radians).
    pub(super) lo: Vec<f64>,
    pub(super) hi: Vec<f64>,
    /// Unit centres, normalised, coordinate-major: `centres[k][i]` is
    /// coordinate k of unit i (so that every step over the units is a
    /// straight loop the compiler vectorises).
    pub(super) centres: Vec<Vec<f64>>,
    /// Output weights W, normalised, coordinate-major like the centres:
    /// `out[k][i]` is row k of unit i's output column.
    pub(super) out: Vec<Vec<f64>>,
    #[serde(skip)]
    pub(super) h: Vec<f64>,
    #[serde(skip)]
    pub(super) z: Vec<f64>,
    #[serde(skip)]
    pub(super) zhat: Vec<f64>,
    /// New at every change of the units or weights: a query thread's copy
    /// with the same revision is the same net (`Oarbf::revision`).
    #[serde(skip)]
    pub(super) revision: Revision,
}

impl PartialEq for Oarbf {
    fn eq(&self, o: &Self) -> bool {
        (self.n, self.m, self.beta_x, self.beta_q, self.eta)
            == (o.n, o.m, o.beta_x, o.beta_q, o.eta)
            && (&self.lo, &self.hi, &self.centres, &self.out) == (&o.lo, &o.hi, &o.centres, &o.out)
    }
}

impl Oarbf {
    /// `task_bounds` (m) and `joint_limits` (rad) give the normalisation;
    /// the first unit sits at (x_home, q_home) with its output column equal
    /// to its centre (§5.1). βq = (n/m)·βx (Eq. 5.2).
    pub fn new(
        task_bounds: &[[f64; 2]],
        joint_limits: &[[f64; 2]],
        x_home: &[f64],
        q_home: &[f64],
        beta_x: f64,
        eta: f64,
    ) -> Result<Self, OarbfError> {
        let (n, m) = (task_bounds.len(), joint_limits.len());
        if n == 0 || m == 0 {
            return Err(OarbfError::Setup(
                "task and joint spaces must not be empty".into(),
            ));
        }
        for [l, h] in task_bounds.iter().chain(joint_limits) {
            if !(l.is_finite() && h.is_finite() && l < h) {
                return Err(OarbfError::Setup(format!(
                    "bound [{l}, {h}]: need finite low < high"
                )));
            }
        }
        if !(beta_x > 0.0 && beta_x.is_finite() && eta > 0.0 && eta.is_finite()) {
            return Err(OarbfError::Setup(format!(
                "beta_x = {beta_x}, eta = {eta}: both must be finite numbers > 0"
            )));
        }
        let mut net = Oarbf {
            n,
            m,
            beta_x,
            beta_q: eq_5_2_beta_q(n, m, beta_x),
            eta,
            lo: task_bounds
                .iter()
                .chain(joint_limits)
                .map(|b| b[0])
                .collect(),
            hi: task_bounds
                .iter()
                .chain(joint_limits)
                .map(|b| b[1])
                .collect(),
            centres: vec![Vec::new(); n + m],
            out: vec![Vec::new(); n + m],
            h: Vec::new(),
            z: vec![0.0; n + m],
            zhat: vec![0.0; n + m],
            revision: Revision::fresh(),
        };
        net.check(x_home, q_home)?;
        let mut z = vec![0.0; n + m];
        net.normalise(x_home, q_home, &mut z);
        net.push_unit(&z, &z);
        Ok(net)
    }

    pub(super) fn push_unit(&mut self, centre: &[f64], col: &[f64]) {
        self.revision.bump();
        for (k, (c, w)) in centre.iter().zip(col).enumerate() {
            self.centres[k].push(*c);
            self.out[k].push(*w);
        }
    }

    /// Which state of the net this is: equal revisions, equal nets (a
    /// clone keeps it; training, a new unit, new units or βq change it).
    pub fn revision(&self) -> Revision {
        self.revision
    }

    pub fn units(&self) -> usize {
        self.centres[0].len()
    }
    pub fn input_dim(&self) -> usize {
        self.n
    }
    pub fn joints(&self) -> usize {
        self.m
    }
    pub fn beta_x(&self) -> f64 {
        self.beta_x
    }
    pub fn beta_q(&self) -> f64 {
        self.beta_q
    }

    /// Overrides Eq. 5.2's βq = (n/m)·βx with an explicit joint-space
    /// spread (normalised units). The thesis tuned βx and βq by pattern
    /// search to favour IK over FK (§5.3); a larger βq lets the joint half
    /// select units more sharply (better branch separation and FK, coarser
    /// IK). Call it before training: the output weights are learned for one
    /// kernel.
    pub fn set_beta_q(&mut self, beta_q: f64) -> Result<(), OarbfError> {
        if !(beta_q > 0.0 && beta_q.is_finite()) {
            return Err(OarbfError::Setup(format!(
                "beta_q = {beta_q}: must be a finite number > 0"
            )));
        }
        self.beta_q = beta_q;
        self.revision.bump();
        Ok(())
    }

    pub(super) fn check(&self, x: &[f64], q: &[f64]) -> Result<(), OarbfError> {
        if x.len() != self.n {
            return Err(OarbfError::Dimension {
                what: "x",
                got: x.len(),
                expected: self.n,
            });
        }
        if q.len() != self.m {
            return Err(OarbfError::Dimension {
                what: "q",
                got: q.len(),
                expected: self.m,
            });
        }
        if x.iter().chain(q).any(|v| !v.is_finite()) {
            return Err(OarbfError::NonFinite {
                what: "sample",
                values: x.iter().chain(q).copied().collect(),
            });
        }
        Ok(())
    }

    pub(super) fn normalise(&self, x: &[f64], q: &[f64], z: &mut [f64]) {
        for (k, v) in x.iter().chain(q).enumerate() {
            z[k] = 2.0 * (v - self.lo[k]) / (self.hi[k] - self.lo[k]) - 1.0;
        }
    }

    pub(super) fn denormalise(&self, k: usize, u: f64) -> f64 {
        self.lo[k] + (u + 1.0) * 0.5 * (self.hi[k] - self.lo[k])
    }

    /// z = [x, q] normalised to [−1, 1] (for the offline baseline).
    pub fn normalised(&self, x: &[f64], q: &[f64]) -> Vec<f64> {
        let mut z = vec![0.0; self.n + self.m];
        self.normalise(x, q, &mut z);
        z
    }

    /// Eq. 5.1 activations for a normalised z (for the offline baseline).
    pub fn activations_of(&self, z: &[f64], h: &mut Vec<f64>) {
        self.activations(z, h, 0..0, &[])
    }

    /// Replaces all units: normalised centres and output columns, `n + m`
    /// values per unit (for the offline baseline's batch fit).
    pub fn set_units(&mut self, centres: &[f64], out: &[f64]) -> Result<(), OarbfError> {
        let d = self.n + self.m;
        if centres.is_empty() || !centres.len().is_multiple_of(d) || out.len() != centres.len() {
            return Err(OarbfError::Setup(format!(
                "{} centre and {} output values for units of {d}",
                centres.len(),
                out.len()
            )));
        }
        if centres.iter().chain(out).any(|v| !v.is_finite()) {
            return Err(OarbfError::Setup("non-finite unit parameters".into()));
        }
        for row in self.centres.iter_mut().chain(self.out.iter_mut()) {
            row.clear();
        }
        for (c, w) in centres.chunks_exact(d).zip(out.chunks_exact(d)) {
            self.push_unit(c, w);
        }
        Ok(())
    }

    /// Parameter sharing (§5.2): a unit centred at the sample an LLM just
    /// inserted a prototype for; its output column copies that of the
    /// nearest unit (in normalised z).
    pub fn add_unit(&mut self, x: &[f64], q: &[f64]) -> Result<(), OarbfError> {
        self.check(x, q)?;
        let d = self.n + self.m;
        let mut z = std::mem::take(&mut self.z);
        z.resize(d, 0.0);
        self.normalise(x, q, &mut z);
        // Squared distances to every unit, in the activation buffer.
        let mut dist = std::mem::take(&mut self.h);
        dist.clear();
        dist.resize(self.units(), 0.0);
        for (row, zk) in self.centres.iter().zip(&z) {
            for (s, c) in dist.iter_mut().zip(row) {
                *s += (c - zk) * (c - zk);
            }
        }
        let nearest = (0..dist.len())
            .min_by(|&a, &b| dist[a].total_cmp(&dist[b]))
            .expect("the net has at least its first unit");
        self.h = dist;
        for k in 0..d {
            let w = self.out[k][nearest];
            self.centres[k].push(z[k]);
            self.out[k].push(w);
        }
        self.revision.bump();
        self.z = z;
        Ok(())
    }
}

#[cfg(test)]
mod tests;
