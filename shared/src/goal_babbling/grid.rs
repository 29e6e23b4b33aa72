//! Uniform-grid spatial index over prototype positions (task space, metres).
//!
//! Cells are hyper-cubes of side `cell`; a neighbourhood query returns every
//! point in the 3ⁿ cells around the query's cell, i.e. at least every point
//! within `cell` of the query. Only for n ≤ [`MAX_DIM`]; callers fall back to a
//! full scan otherwise.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

pub const MAX_DIM: usize = 4;

type Key = [i32; MAX_DIM];

/// Small multiplicative hasher for integer cell keys (no DoS concern here).
#[derive(Default)]
pub struct CellHasher(u64);

impl Hasher for CellHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }
    fn write_i32(&mut self, i: i32) {
        self.write_u64(i as u32 as u64);
    }
    fn write_u64(&mut self, i: u64) {
        self.0 = (self.0.rotate_left(5) ^ i).wrapping_mul(0x51_7C_C1_B7_27_22_0A_95);
    }
}

#[derive(Debug, Clone, Default)]
pub struct Grid {
    cell: f64,
    dim: usize,
    cells: HashMap<Key, Vec<u32>, BuildHasherDefault<CellHasher>>,
}

impl Grid {
    pub fn new(dim: usize, cell: f64) -> Self {
        assert!(dim <= MAX_DIM && cell > 0.0);
        Grid {
            cell,
            dim,
            cells: HashMap::default(),
        }
    }

    pub fn cell(&self) -> f64 {
        self.cell
    }

    fn key(&self, x: &[f64]) -> Key {
        let mut k = [0i32; MAX_DIM];
        for (d, &v) in x.iter().enumerate().take(self.dim) {
            k[d] = (v / self.cell)
                .floor()
                .clamp(i32::MIN as f64 + 2.0, i32::MAX as f64 - 2.0) as i32;
        }
        k
    }

    pub fn insert(&mut self, x: &[f64], id: u32) {
        let k = self.key(x);
        self.cells.entry(k).or_default().push(id);
    }

    /// Appends to `out` the ids in the 3ⁿ cells around `x`.
    pub fn neighbourhood(&self, x: &[f64], out: &mut Vec<u32>) {
        let centre = self.key(x);
        let combos = 3usize.pow(self.dim as u32);
        for c in 0..combos {
            let mut k = centre;
            let mut rest = c;
            for kd in k.iter_mut().take(self.dim) {
                *kd += (rest % 3) as i32 - 1;
                rest /= 3;
            }
            if let Some(ids) = self.cells.get(&k) {
                out.extend_from_slice(ids);
            }
        }
    }
}
