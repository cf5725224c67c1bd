//! What the scenario crate's integration tests share.

use std::path::Path;

use greentime_scenario::{Scenario, ScenarioError};

/// The default scenario file (`my.toml`) and net, each with an edit, loaded from a temporary
/// folder.
pub fn scenario_with(
    edit: impl Fn(&str) -> String,
    edit_net: impl Fn(&str) -> String,
) -> Result<Scenario, ScenarioError> {
    let dir = tempfile::tempdir().unwrap();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/second-ring-road");
    let net = std::fs::read_to_string(src.join("intersection.net.xml")).unwrap();
    std::fs::write(dir.path().join("intersection.net.xml"), edit_net(&net)).unwrap();
    let text = edit(&std::fs::read_to_string(src.join("scenario.toml")).unwrap());
    let path = dir.path().join("my.toml");
    std::fs::write(&path, text).unwrap();
    Scenario::from_file(&path)
}
