//! `[oarbf]` and `[[branches]]`: the Online Associative RBF network's
//! spreads and query settings (§5.1–5.2), and the solution branches' home
//! postures.

use super::file::{BranchSection, OarbfSection};
use super::problems::Problems;
use super::{BranchConfig, OarbfConfig};
use crate::robot::Robot;
use babble::oarbf::QueryParams;

/// The OARBF settings, defaults for every key left out.
pub(super) fn config(o: &OarbfSection, p: &mut Problems) -> OarbfConfig {
    let mut query = QueryParams::default();
    if let Some(e) = o.e_th {
        query.e_th = e;
    }
    if let Some(t) = o.fixed_point_tol {
        query.fixed_point_tol = t;
    }
    if let Some(w) = o.seed_window {
        query.seed_window = w;
    }
    if let Some(r) = o.retarget_rounds {
        query.retarget_rounds = r;
    }
    if let Some(a) = o.retarget_above {
        query.retarget_above = a;
    }
    if let Some(i) = o.max_iterations {
        query.max_iterations = i;
    }
    if !(o.beta_x > 0.0 && o.beta_x.is_finite()) {
        p.push(format!(
            "oarbf.beta_x = {}: must be a finite number > 0",
            o.beta_x
        ));
    }
    if let Some(b) = o.beta_q {
        if !(b > 0.0 && b.is_finite()) {
            p.push(format!(
                "oarbf.beta_q = {b}: must be a finite number > 0 (or left out: n/m * beta_x)"
            ));
        }
    }
    if !(query.e_th > 0.0 && query.e_th.is_finite()) {
        p.push(format!(
            "oarbf.e_th = {}: must be a finite number > 0 metres",
            query.e_th
        ));
    }
    if !(query.fixed_point_tol > 0.0 && query.fixed_point_tol.is_finite()) {
        p.push(format!(
            "oarbf.fixed_point_tol = {}: must be a finite number > 0 (normalised units)",
            query.fixed_point_tol
        ));
    }
    if !(query.seed_window >= 0.0 && query.seed_window.is_finite()) {
        p.push(format!(
            "oarbf.seed_window = {}: must be a finite number >= 0 (0: IK starts from the previous posture itself)",
            query.seed_window
        ));
    }
    if query.max_iterations == 0 {
        p.push("oarbf.max_iterations = 0: must be >= 1");
    }
    if !(query.retarget_above >= 0.0 && query.retarget_above.is_finite()) {
        p.push(format!(
            "oarbf.retarget_above = {}: must be a finite number >= 0 metres",
            query.retarget_above
        ));
    }
    OarbfConfig {
        beta_x: o.beta_x,
        beta_q: o.beta_q,
        query,
    }
}

/// The solution branches whose home postures fit the robot.
pub(super) fn branches(b: &[BranchSection], robot: &Robot, p: &mut Problems) -> Vec<BranchConfig> {
    let m = robot.dof();
    let mut out = Vec::new();
    for (i, b) in b.iter().enumerate() {
        let key = format!("branches[{i}].home");
        if b.home.len() != m {
            p.push(format!(
                "{key} = {:?}: has {} joints, the robot has {m}",
                b.home,
                b.home.len()
            ));
        } else if p.finite(&key, &b.home) {
            if let Some((j, q)) = b
                .home
                .iter()
                .zip(robot.limits())
                .enumerate()
                .find(|(_, (q, [lo, hi]))| *q < lo || *q > hi)
                .map(|(j, (q, _))| (j, q))
            {
                p.push(format!("{key}[{j}] = {q}: outside its joint limits"));
            } else {
                out.push(BranchConfig {
                    name: b.name.clone(),
                    home: b.home.clone(),
                    x_home: robot.fk_vec(&b.home),
                    epochs: b.epochs,
                });
            }
        }
    }
    out
}
