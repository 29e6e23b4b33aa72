//! The loops over the prototypes near x that every evaluation and
//! training step of the LLM runs (Eq. 2's responsibilities and blend, the
//! slope, Eq. 5's gradient step), each for the task dimension known when
//! compiled (n = 2, 3) or read at run time.

use super::{Llm, Scratch, CUTOFF_T, GRID_REACH};
use crate::goal_babbling::grid::Grid;

impl Llm {
    /// Fills `s` with the prototypes that matter at x: indices, χᵢ, and
    /// normalised responsibilities bᵢ (Eq. 2). `full` forces the full sum.
    pub(super) fn gather(&self, x: &[f64], s: &mut Scratch, full: bool) {
        match self.d.n {
            2 => self.gather_n::<2>(x, s, full),
            3 => self.gather_n::<3>(x, s, full),
            _ => self.gather_n::<0>(x, s, full),
        }
    }

    /// [`gather`](Self::gather) for task dimension `N` known when compiled
    /// (0: `self.d.n`, read at run time). The same operations in the same
    /// order for every `N`, so the same bits; a known `N` lets the loops
    /// over the coordinates unroll.
    #[inline(always)]
    fn gather_n<const N: usize>(&self, x: &[f64], s: &mut Scratch, full: bool) {
        let n = if N == 0 { self.d.n } else { N };
        let inv_r = 1.0 / self.d.radius;
        s.cand.clear();
        let mut use_grid = false;
        if let (Some(g), false) = (&self.grid, full) {
            g.neighbourhood(x, &mut s.cand);
            use_grid = true;
        }
        loop {
            s.idx.clear();
            s.chi.clear();
            s.b.clear();
            s.nearest = None;
            s.second = None;
            let count = if use_grid { s.cand.len() } else { self.len() };
            for c in 0..count {
                let i = if use_grid { s.cand[c] } else { c as u32 };
                let p = &self.d.protos[i as usize * n..(i as usize + 1) * n];
                let mut d2 = 0.0;
                for k in 0..n {
                    let chi = (x[k] - p[k]) * inv_r;
                    d2 += chi * chi;
                }
                s.idx.push(i);
                s.b.push(d2); // squared χ norm for now
                match s.nearest {
                    Some((_, dn)) if d2 >= dn => {
                        if s.second.is_none_or(|(_, ds)| d2 < ds) {
                            s.second = Some((i, d2));
                        }
                    }
                    _ => {
                        s.second = s.nearest;
                        s.nearest = Some((i, d2));
                    }
                }
            }
            // The grid answer is exact only when the nearest prototype is close
            // enough that everything outside the 3ⁿ cells is negligible.
            let ok = !use_grid
                || s.nearest
                    .is_some_and(|(_, d2)| d2 <= GRID_REACH * GRID_REACH);
            if ok {
                break;
            }
            use_grid = false;
        }
        let d2min = s.nearest.map_or(0.0, |(_, d)| d);
        if !full {
            // Drop prototypes whose relative weight is below e^(−T) before the
            // costly part, so the work per query is bounded by local density.
            let mut keep = 0;
            for j in 0..s.idx.len() {
                if s.b[j] - d2min <= CUTOFF_T {
                    s.idx[keep] = s.idx[j];
                    s.b[keep] = s.b[j];
                    keep += 1;
                }
            }
            s.idx.truncate(keep);
            s.b.truncate(keep);
        }
        // χᵢ = (x − cᵢ) / r of the prototypes kept, computed as the
        // distances above were (most candidates of the grid's cells lie
        // beyond the cut-off).
        for &i in &s.idx {
            let p = &self.d.protos[i as usize * n..(i as usize + 1) * n];
            for k in 0..n {
                s.chi.push((x[k] - p[k]) * inv_r);
            }
        }
        let mut total = 0.0;
        for b in s.b.iter_mut() {
            *b = (-(*b - d2min)).exp();
            total += *b;
        }
        let inv = 1.0 / total;
        for b in s.b.iter_mut() {
            *b *= inv;
        }
        // Second-nearest must be exact for the ITM edge rule; the grid only
        // guarantees points within one cell side.
        if use_grid {
            let cell = self.grid.as_ref().map_or(0.0, Grid::cell) * inv_r;
            if s.second.is_none_or(|(_, d2)| d2 > cell * cell) && self.len() > 1 {
                s.second = None;
                for i in 0..self.len() as u32 {
                    if Some(i) == s.nearest.map(|n| n.0) {
                        continue;
                    }
                    let d2 = self.chi2(x, i as usize);
                    if s.second.is_none_or(|(_, ds)| d2 < ds) {
                        s.second = Some((i, d2));
                    }
                }
            }
        }
    }

    pub(super) fn chi2(&self, x: &[f64], i: usize) -> f64 {
        let p = self.prototype(i);
        x.iter()
            .zip(p)
            .map(|(a, b)| ((a - b) / self.d.radius).powi(2))
            .sum()
    }

    /// Local model values vᵢ = W⁽ⁱ⁾χᵢ + o⁽ⁱ⁾ for the gathered prototypes, and
    /// Ĝ(x) = Σ bᵢ vᵢ into `out` (Eq. 2).
    pub(super) fn blend(&self, s: &mut Scratch, out: &mut [f64]) {
        match self.d.n {
            2 => self.blend_n::<2>(s, out),
            3 => self.blend_n::<3>(s, out),
            _ => self.blend_n::<0>(s, out),
        }
    }

    /// [`blend`](Self::blend) for task dimension `N` (as
    /// [`gather_n`](Self::gather_n)).
    #[inline(always)]
    fn blend_n<const N: usize>(&self, s: &mut Scratch, out: &mut [f64]) {
        let (n, m) = (if N == 0 { self.d.n } else { N }, self.d.m);
        out.fill(0.0);
        s.v.clear();
        for (j, &i) in s.idx.iter().enumerate() {
            let i = i as usize;
            let chi = &s.chi[j * n..(j + 1) * n];
            let w = &self.d.slopes[i * m * n..(i + 1) * m * n];
            let o = &self.d.offsets[i * m..(i + 1) * m];
            let b = s.b[j];
            for a in 0..m {
                let row = &w[a * n..(a + 1) * n];
                let mut v = o[a];
                for k in 0..n {
                    v += row[k] * chi[k];
                }
                s.v.push(v);
                out[a] += b * v;
            }
        }
    }

    pub(super) fn scaled_slope(&self, s: &Scratch, j: &mut [f64]) {
        let (n, m) = (self.d.n, self.d.m);
        let mut chibar = [0.0f64; 16];
        let mut chibar_v = vec![0.0; if n > 16 { n } else { 0 }];
        let chibar: &mut [f64] = if n <= 16 {
            &mut chibar[..n]
        } else {
            &mut chibar_v
        };
        for (jj, &b) in s.b.iter().enumerate() {
            for k in 0..n {
                chibar[k] += b * s.chi[jj * n + k];
            }
        }
        j.fill(0.0);
        for (jj, &i) in s.idx.iter().enumerate() {
            let i = i as usize;
            let b = s.b[jj];
            let w = &self.d.slopes[i * m * n..(i + 1) * m * n];
            for a in 0..m {
                let v = s.v[jj * m + a];
                for k in 0..n {
                    j[a * n + k] += b * (w[a * n + k] - 2.0 * v * (s.chi[jj * n + k] - chibar[k]));
                }
            }
        }
    }

    /// Eq. 5's gradient step on the gathered prototypes of `s`, toward q⁺
    /// (rad) from Ĝ(x⁺) = `g`, rate η·w = `eta_w`; task dimension `N` as
    /// in [`gather_n`](Self::gather_n).
    #[inline(always)]
    pub(super) fn step_n<const N: usize>(&mut self, s: &Scratch, q: &[f64], g: &[f64], eta_w: f64) {
        let (n, m) = (if N == 0 { self.d.n } else { N }, self.d.m);
        for (jj, &i) in s.idx.iter().enumerate() {
            let i = i as usize;
            let k = eta_w * s.b[jj];
            if k < 1e-300 {
                continue;
            }
            let chi = &s.chi[jj * n..(jj + 1) * n];
            for a in 0..m {
                let e = k * (q[a] - g[a]);
                self.d.offsets[i * m + a] += e;
                let row = &mut self.d.slopes[(i * m + a) * n..(i * m + a + 1) * n];
                for kk in 0..n {
                    row[kk] += e * chi[kk];
                }
            }
        }
    }
}
