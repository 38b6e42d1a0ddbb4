//! Two real `softpca` processes that want the same model set at the same time, on the coarse grid
//! with a fresh cache folder: both succeed, the set is trained once (the other process waits on
//! the entry's lock and loads the file), and the folder ends with one valid model file and no
//! temporary files.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use serde_json::Value;
use softpca::{models::MODEL_EXTENSION, models::ModelSet};
use std::path::PathBuf;
use std::process::{Command, Stdio};

use crate::common::{data_dir, softpca_bin};

#[test]
fn two_processes_training_the_same_models_train_once_and_leave_one_valid_file() {
    let Some(data) = data_dir() else { return };
    let cache = tempfile::tempdir().unwrap();
    let spawn = || {
        Command::new(softpca_bin())
            .args(["train", "--grid", "coarse", "--json", "--data"])
            .arg(&data)
            .arg("--out")
            .arg(cache.path())
            .env("SOFTPCA_DATA", &data)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (spawn(), spawn());
    let outs = [a.wait_with_output().unwrap(), b.wait_with_output().unwrap()];
    let mut from_cache = Vec::new();
    let mut files = Vec::new();
    for o in &outs {
        assert!(
            o.status.success(),
            "softpca train failed: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let v: Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
        from_cache.push(v["from_cache"].as_bool().unwrap());
        files.push(PathBuf::from(v["model_file"].as_str().unwrap()));
    }
    assert_eq!(files[0], files[1], "both name the same cache entry");
    from_cache.sort();
    assert_eq!(
        from_cache,
        [false, true],
        "one process trains, the other waits and loads its file"
    );
    let names: Vec<String> = std::fs::read_dir(cache.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    let models: Vec<&String> = names
        .iter()
        .filter(|n| n.ends_with(&format!(".{MODEL_EXTENSION}")))
        .collect();
    assert_eq!(models.len(), 1, "{names:?}");
    assert!(
        names
            .iter()
            .all(|n| n.ends_with(&format!(".{MODEL_EXTENSION}"))
                || n.ends_with(&format!(".{MODEL_EXTENSION}.lock"))),
        "no temporary files left: {names:?}"
    );
    let set = ModelSet::load(&files[0]).expect("the cache file is valid");
    assert!(set.perceptual.is_some());
}
