//! What the distance-map tests share: where the displacement-mapping demo's maps are.

use std::io::Write;
use std::path::PathBuf;

/// The demo's height, colour and normal maps may not be committed (they are the chapter's, not
/// ours); the developers keep them in a data folder beside the checkout, relative to the
/// workspace root here. `DISPMAP_DEMO_DIR` points elsewhere.
const DEFAULT_DIR: &str = "../shared/data/dispmap-demo";

/// The folder holding the demo's `files`. A test that needs them fails, naming the folder and
/// the missing file, unless `DISPMAP_DEMO_DIR=absent` says the data is missing on purpose: then
/// this prints that the test is skipped and why, and returns `None`.
pub fn demo_data(test: &str, files: &[&str]) -> Option<PathBuf> {
    let var = std::env::var("DISPMAP_DEMO_DIR").ok();
    if var.as_deref() == Some("absent") {
        // Written to stderr itself, not through eprintln!, which the test harness captures and
        // shows only for failures: a skip must be seen.
        let _ = writeln!(
            std::io::stderr(),
            "SKIPPED {test}: DISPMAP_DEMO_DIR=absent says the demo's maps are not here"
        );
        return None;
    }
    let dir = match var {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("..")
            .join(DEFAULT_DIR),
    };
    for f in files {
        let p = dir.join(f);
        assert!(
            p.is_file(),
            "{test} needs the displacement-mapping demo's maps and {} is missing: point \
             DISPMAP_DEMO_DIR at the folder that holds them, or set DISPMAP_DEMO_DIR=absent to \
             skip this test on purpose",
            p.display()
        );
    }
    Some(dir)
}
