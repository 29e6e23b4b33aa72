//! Training: Eq. 5.4–5.5's gradient step on the output weights.

use super::{Oarbf, OarbfError};

impl Oarbf {
    /// Eq. 5.4–5.5: one gradient step on E = ½·w·‖z − ẑ‖² for the sample
    /// (x, q) with Goal-Babbling weight `w` (the ½ only rescales η, as for
    /// the LLM).
    pub fn train(&mut self, x: &[f64], q: &[f64], w: f64) -> Result<(), OarbfError> {
        self.check(x, q)?;
        if !(w.is_finite() && w >= 0.0) {
            return Err(OarbfError::NonFinite {
                what: "weight",
                values: vec![w],
            });
        }
        if w == 0.0 {
            return Ok(());
        }
        let d = self.n + self.m;
        let (mut z, mut zhat, mut h) = (
            std::mem::take(&mut self.z),
            std::mem::take(&mut self.zhat),
            std::mem::take(&mut self.h),
        );
        z.resize(d, 0.0);
        zhat.resize(d, 0.0);
        self.normalise(x, q, &mut z);
        self.activations(&z, &mut h, 0..0, &[]);
        self.output(&h, &mut zhat);
        let g = self.eta * w;
        for (k, row) in self.out.iter_mut().enumerate() {
            let e = g * (z[k] - zhat[k]);
            for (o, &hi) in row.iter_mut().zip(&h) {
                *o += e * hi;
            }
        }
        (self.z, self.zhat, self.h) = (z, zhat, h);
        self.revision.bump();
        Ok(())
    }
}
