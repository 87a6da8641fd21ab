//! Scenario files.

use crate::common::scenario::{Scenario, ScenarioError};
use std::path::Path;

/// Reads and validates a scenario file.
pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| ScenarioError::Io(path.display().to_string(), e))?;
    Scenario::parse(&text)
}
