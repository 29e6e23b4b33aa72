//! The list of problems one validation collects.

use super::ScenarioError;

/// Every problem found so far, each naming its key and value.
#[derive(Debug, Default)]
pub(super) struct Problems(Vec<String>);

impl Problems {
    pub(super) fn push(&mut self, problem: impl Into<String>) {
        self.0.push(problem.into());
    }

    /// True when every value is finite; otherwise records the key.
    pub(super) fn finite(&mut self, key: &str, v: &[f64]) -> bool {
        if v.iter().any(|x| !x.is_finite()) {
            self.push(format!("{key} = {v:?}: non-finite number"));
            false
        } else {
            true
        }
    }

    pub(super) fn extend(&mut self, problems: impl IntoIterator<Item = String>) {
        self.0.extend(problems);
    }

    pub(super) fn into_error(self, path: &str) -> ScenarioError {
        ScenarioError::Invalid {
            path: path.into(),
            problems: self.0,
        }
    }

    /// `Err` with everything found so far, if anything was.
    pub(super) fn bail(&mut self, path: &str) -> Result<(), ScenarioError> {
        if self.0.is_empty() {
            Ok(())
        } else {
            Err(std::mem::take(self).into_error(path))
        }
    }
}
