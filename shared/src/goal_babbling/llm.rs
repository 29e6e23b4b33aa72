//! Local Linear Map: the inverse estimate Ĝ(x) (thesis Appendix .1, Eq. 1–5).
//!
//! Prototypes xp⁽ⁱ⁾ (metres) carry local linear models W⁽ⁱ⁾χᵢ + o⁽ⁱ⁾ (radians)
//! with χᵢ = (x − xp⁽ⁱ⁾)/r, blended by normalised Gaussian responsibilities.
//! New prototypes are inserted by the radius rule with value- and
//! slope-preserving initialisation (Eq. 3), so insertion never makes the map
//! jump. Prototype neighbourhood edges follow an Instantaneous Topological Map
//! (Jockusch & Ritter 1999); prototypes are never moved (SPEC §3.1 choice).
//!
//! **Responsibility cut-off.** Responsibilities are computed relative to the
//! nearest prototype, bᵢ ∝ exp(−(‖χᵢ‖² − ‖χ_min‖²)), which is the same
//! normalised value and never underflows far outside the map. A uniform grid of
//! cell side s = r·√(D²+T) (D = 2, T = 30) returns every prototype within s of
//! the query; when the nearest prototype lies within D·r, every prototype left
//! out has relative weight below e^(−T) ≈ 9·10⁻¹⁴, so the result matches the
//! full sum far below 10⁻⁹ (tested). Otherwise the map falls back to the full
//! sum. Candidates beyond the cut-off are dropped after the (cheap) distance
//! test, so the costly part — exponentials and local models — runs on at most
//! the prototypes within √(D²+T)·r: the per-sample cost depends on local
//! prototype density, not on the prototype count.

use crate::goal_babbling::grid::{Grid, MAX_DIM};
use crate::support::revision::Revision;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Relative log-weight beyond which a prototype is left out (see module doc).
const CUTOFF_T: f64 = 30.0;
/// Nearest-prototype distance, in radii, up to which the grid answer is exact.
const GRID_REACH: f64 = 2.0;

#[derive(Debug, Error, PartialEq)]
pub enum LlmError {
    #[error("expected a {what} of dimension {expected}, got {got}")]
    Dimension {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("non-finite value in {what}: {values:?}")]
    NonFinite {
        what: &'static str,
        values: Vec<f64>,
    },
    #[error("invalid LLM parameter: {0}")]
    Parameter(String),
    #[error("inconsistent stored LLM: {0}")]
    Corrupt(String),
}

/// Working memory for one evaluation; owned by the caller so that queries
/// through `&Llm` allocate nothing once the buffers have grown.
#[derive(Debug, Clone, Default)]
pub struct Scratch {
    cand: Vec<u32>,
    idx: Vec<u32>,
    chi: Vec<f64>,
    b: Vec<f64>,
    v: Vec<f64>,
    nearest: Option<(u32, f64)>,
    second: Option<(u32, f64)>,
}

/// Result of one training step, for logging and parameter sharing (OARBF).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrainOutcome {
    /// Index of the prototype inserted at this sample, if any.
    pub inserted: Option<usize>,
    /// Whether the gradient step was applied (weight > 0).
    pub updated: bool,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
struct LlmData {
    n: usize,
    m: usize,
    radius: f64,
    eta: f64,
    protos: Vec<f64>,
    offsets: Vec<f64>,
    slopes: Vec<f64>,
    edges: Vec<Vec<u32>>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(into = "LlmData", try_from = "LlmData")]
pub struct Llm {
    d: LlmData,
    grid: Option<Grid>,
    scratch: Scratch,
    /// New at every training step: a copy with the same revision is the
    /// same map ([`Llm::revision`]).
    revision: Revision,
}

impl From<Llm> for LlmData {
    fn from(l: Llm) -> Self {
        l.d
    }
}

impl TryFrom<LlmData> for Llm {
    type Error = LlmError;
    fn try_from(d: LlmData) -> Result<Self, LlmError> {
        let p = d.edges.len();
        let bad = |s: String| Err(LlmError::Corrupt(s));
        if d.n == 0 || d.m == 0 || !(d.radius > 0.0) || !d.radius.is_finite() || !d.eta.is_finite()
        {
            return bad(format!("n={} m={} r={} eta={}", d.n, d.m, d.radius, d.eta));
        }
        if d.protos.len() != p * d.n
            || d.offsets.len() != p * d.m
            || d.slopes.len() != p * d.m * d.n
        {
            return bad(format!("array lengths do not match {p} prototypes"));
        }
        if d.edges.iter().flatten().any(|&j| j as usize >= p) {
            return bad("edge to a missing prototype".into());
        }
        let mut l = Llm {
            grid: None,
            scratch: Scratch::default(),
            revision: Revision::fresh(),
            d,
        };
        l.rebuild_index();
        Ok(l)
    }
}

impl PartialEq for Llm {
    fn eq(&self, o: &Self) -> bool {
        self.d == o.d
    }
}

fn check_finite(what: &'static str, v: &[f64]) -> Result<(), LlmError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(LlmError::NonFinite {
            what,
            values: v.to_vec(),
        })
    }
}

impl Llm {
    /// A map with one prototype at x_home whose model is the constant q_home
    /// (o⁽¹⁾ = q_home, W⁽¹⁾ = 0). `radius` r in metres, `eta` the learning rate.
    pub fn new(x_home: &[f64], q_home: &[f64], radius: f64, eta: f64) -> Result<Self, LlmError> {
        check_finite("x_home", x_home)?;
        check_finite("q_home", q_home)?;
        if x_home.is_empty() || q_home.is_empty() {
            return Err(LlmError::Parameter("empty x_home or q_home".into()));
        }
        if !(radius > 0.0 && radius.is_finite()) {
            return Err(LlmError::Parameter(format!(
                "radius must be > 0 metres, got {radius}"
            )));
        }
        if !(eta > 0.0 && eta.is_finite()) {
            return Err(LlmError::Parameter(format!("eta must be > 0, got {eta}")));
        }
        let (n, m) = (x_home.len(), q_home.len());
        let mut l = Llm {
            d: LlmData {
                n,
                m,
                radius,
                eta,
                protos: x_home.to_vec(),
                offsets: q_home.to_vec(),
                slopes: vec![0.0; m * n],
                edges: vec![Vec::new()],
            },
            grid: None,
            scratch: Scratch::default(),
            revision: Revision::fresh(),
        };
        l.rebuild_index();
        Ok(l)
    }

    fn rebuild_index(&mut self) {
        let n = self.d.n;
        self.grid = (n <= MAX_DIM).then(|| {
            let mut g = Grid::new(
                n,
                self.d.radius * (GRID_REACH * GRID_REACH + CUTOFF_T).sqrt(),
            );
            for i in 0..self.len() {
                g.insert(&self.d.protos[i * n..(i + 1) * n], i as u32);
            }
            g
        });
    }

    pub fn input_dim(&self) -> usize {
        self.d.n
    }
    pub fn output_dim(&self) -> usize {
        self.d.m
    }
    pub fn radius(&self) -> f64 {
        self.d.radius
    }
    pub fn eta(&self) -> f64 {
        self.d.eta
    }
    /// Number of prototypes.
    pub fn len(&self) -> usize {
        self.d.edges.len()
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    pub fn prototype(&self, i: usize) -> &[f64] {
        &self.d.protos[i * self.d.n..(i + 1) * self.d.n]
    }
    pub fn offset(&self, i: usize) -> &[f64] {
        &self.d.offsets[i * self.d.m..(i + 1) * self.d.m]
    }
    /// W⁽ⁱ⁾, row-major m×n.
    pub fn slope(&self, i: usize) -> &[f64] {
        let s = self.d.m * self.d.n;
        &self.d.slopes[i * s..(i + 1) * s]
    }
    /// ITM neighbours of prototype i.
    pub fn neighbours(&self, i: usize) -> &[u32] {
        &self.d.edges[i]
    }
    pub fn edge_count(&self) -> usize {
        self.d.edges.iter().map(Vec::len).sum::<usize>() / 2
    }

    /// Distance from x to the nearest prototype (metres): how far a query
    /// lies from where the map has been trained.
    pub fn nearest_distance(&self, x: &[f64]) -> Result<f64, LlmError> {
        self.check_x(x)?;
        Ok((0..self.len())
            .map(|i| self.chi2(x, i))
            .fold(f64::INFINITY, f64::min)
            .sqrt()
            * self.d.radius)
    }

    fn check_x(&self, x: &[f64]) -> Result<(), LlmError> {
        if x.len() != self.d.n {
            return Err(LlmError::Dimension {
                what: "task-space position",
                expected: self.d.n,
                got: x.len(),
            });
        }
        check_finite("task-space position", x)
    }

    /// Ĝ(x), Eq. 2, into `out` (radians). Allocates nothing once `s` has grown.
    pub fn predict_into(
        &self,
        x: &[f64],
        out: &mut [f64],
        s: &mut Scratch,
    ) -> Result<(), LlmError> {
        self.check_x(x)?;
        if out.len() != self.d.m {
            return Err(LlmError::Dimension {
                what: "output buffer",
                expected: self.d.m,
                got: out.len(),
            });
        }
        self.gather(x, s, false);
        self.blend(s, out);
        Ok(())
    }

    /// Ĝ(x), Eq. 2 (convenience; allocates).
    pub fn predict(&self, x: &[f64]) -> Result<Vec<f64>, LlmError> {
        let mut out = vec![0.0; self.d.m];
        self.predict_into(x, &mut out, &mut Scratch::default())?;
        Ok(out)
    }

    /// Ĝ(x) by the full sum over all prototypes (reference for the cut-off).
    pub fn predict_full(&self, x: &[f64]) -> Result<Vec<f64>, LlmError> {
        self.check_x(x)?;
        let mut s = Scratch::default();
        let mut out = vec![0.0; self.d.m];
        self.gather(x, &mut s, true);
        self.blend(&mut s, &mut out);
        Ok(out)
    }

    /// Ĝ(x) and r·∂Ĝ/∂x (m×n row-major) at x. With vᵢ = W⁽ⁱ⁾χᵢ + o⁽ⁱ⁾ and
    /// χ̄ = Σ bⱼχⱼ: r·J = Σ bᵢW⁽ⁱ⁾ − 2 Σ bᵢ vᵢ (χᵢ − χ̄)ᵀ.
    pub fn value_and_scaled_slope(&self, x: &[f64]) -> Result<(Vec<f64>, Vec<f64>), LlmError> {
        self.check_x(x)?;
        let mut s = Scratch::default();
        let mut g = vec![0.0; self.d.m];
        let mut j = vec![0.0; self.d.m * self.d.n];
        self.gather(x, &mut s, false);
        self.blend(&mut s, &mut g);
        self.scaled_slope(&s, &mut j);
        Ok((g, j))
    }

    /// Which state of the map this is: equal revisions, equal maps (a
    /// clone keeps it, every training step changes it).
    pub fn revision(&self) -> Revision {
        self.revision
    }

    /// One online training step on sample (x⁺, q⁺, w) (Eq. 3–5):
    /// radius-rule insertion, ITM edge update, and one gradient step
    /// θ ← θ − η ∂Eₜ/∂θ on Eₜ = ½ w ‖q⁺ − Ĝ(x⁺)‖² (the ½ is the usual LLM
    /// convention, it only rescales η): o⁽ⁱ⁾ += η w bᵢ e, W⁽ⁱ⁾ += η w bᵢ e χᵢᵀ.
    /// A sample with w ≤ 0 carries no information and changes nothing.
    pub fn train(&mut self, x: &[f64], q: &[f64], w: f64) -> Result<TrainOutcome, LlmError> {
        self.check_x(x)?;
        if q.len() != self.d.m {
            return Err(LlmError::Dimension {
                what: "joint configuration",
                expected: self.d.m,
                got: q.len(),
            });
        }
        check_finite("joint configuration", q)?;
        if !w.is_finite() {
            return Err(LlmError::NonFinite {
                what: "sample weight",
                values: vec![w],
            });
        }
        if w <= 0.0 {
            return Ok(TrainOutcome {
                inserted: None,
                updated: false,
            });
        }
        self.revision.bump();
        let mut s = std::mem::take(&mut self.scratch);
        let (n, m) = (self.d.n, self.d.m);
        let mut g = [0.0f64; 32];
        let mut gv = vec![0.0; if m > 32 { m } else { 0 }];
        let g: &mut [f64] = if m <= 32 { &mut g[..m] } else { &mut gv };

        self.gather(x, &mut s, false);
        let mut inserted = None;
        let nearest_d2 = s.nearest.map_or(f64::INFINITY, |(_, d)| d);
        if nearest_d2 >= 1.0 {
            // Eq. 3: o = Ĝ(x_new), W = r·∂Ĝ/∂x at x_new, from the full sum so
            // the value is kept exactly (insertions are rare; O(P) is fine).
            self.gather(x, &mut s, true);
            self.blend(&mut s, g);
            let mut j = vec![0.0; m * n];
            self.scaled_slope(&s, &mut j);
            let id = self.len();
            self.d.protos.extend_from_slice(x);
            self.d.offsets.extend_from_slice(g);
            self.d.slopes.extend_from_slice(&j);
            self.d.edges.push(Vec::new());
            if let Some((near, _)) = s.nearest {
                self.connect(id as u32, near);
            }
            if let Some(grid) = &mut self.grid {
                grid.insert(x, id as u32);
            }
            inserted = Some(id);
            self.gather(x, &mut s, false);
        } else {
            self.itm_update(&s);
        }
        self.blend(&mut s, g);
        let eta_w = self.d.eta * w;
        match n {
            2 => self.step_n::<2>(&s, q, g, eta_w),
            3 => self.step_n::<3>(&s, q, g, eta_w),
            _ => self.step_n::<0>(&s, q, g, eta_w),
        }
        self.scratch = s;
        Ok(TrainOutcome {
            inserted,
            updated: true,
        })
    }

    fn connect(&mut self, a: u32, b: u32) {
        if a == b || self.d.edges[a as usize].contains(&b) {
            return;
        }
        self.d.edges[a as usize].push(b);
        self.d.edges[b as usize].push(a);
    }

    fn disconnect(&mut self, a: u32, b: u32) {
        self.d.edges[a as usize].retain(|&x| x != b);
        self.d.edges[b as usize].retain(|&x| x != a);
    }

    /// ITM edge adaptation: connect the nearest and second-nearest prototype;
    /// drop each edge (nearest, k) whose Thales sphere contains the second.
    fn itm_update(&mut self, s: &Scratch) {
        let (Some((nn, _)), Some((ss, _))) = (s.nearest, s.second) else {
            return;
        };
        self.connect(nn, ss);
        let n = self.d.n;
        let pn = nn as usize * n;
        let ps = ss as usize * n;
        let mut k = 0;
        while k < self.d.edges[nn as usize].len() {
            let other = self.d.edges[nn as usize][k];
            if other != ss {
                let po = other as usize * n;
                let dot: f64 = (0..n)
                    .map(|d| {
                        (self.d.protos[pn + d] - self.d.protos[ps + d])
                            * (self.d.protos[po + d] - self.d.protos[ps + d])
                    })
                    .sum();
                if dot < 0.0 {
                    self.disconnect(nn, other);
                    continue;
                }
            }
            k += 1;
        }
    }
}

mod kernels;
#[cfg(test)]
mod tests;
