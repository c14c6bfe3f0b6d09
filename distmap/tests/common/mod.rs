//! What the distance-map tests share: where the displacement-mapping demo's maps are.

use std::io::Write;
use std::path::PathBuf;

/// The demo's height, colour and normal maps may not be committed (they are the chapter's, not
/// ours); the developers keep them in a data folder beside the checkout, relative to the
/// workspace root here. `DISPMAP_DEMO_DIR` points elsewhere.
const DEFAULT_DIR: &str = "../shared/data/dispmap-demo";

/// The folder holding the demo's `files`. The maps live outside the repository, so a test that
/// needs them is skipped, visibly (a line on stderr saying which test and which file), where
/// the default folder or a file in it is missing; it fails where `DISPMAP_DEMO_DIR` names a
/// folder that lacks them (the data was asked for), and is skipped on purpose with
/// `DISPMAP_DEMO_DIR=absent`.
pub fn demo_data(test: &str, files: &[&str]) -> Option<PathBuf> {
    // Written to stderr itself, not through eprintln!, which the test harness captures and
    // shows only for failures: a skip must be seen.
    let skip = |why: String| {
        let _ = writeln!(std::io::stderr(), "SKIPPED {test}: {why}");
        None
    };
    let var = std::env::var("DISPMAP_DEMO_DIR").ok();
    if var.as_deref() == Some("absent") {
        return skip("DISPMAP_DEMO_DIR=absent says the demo's maps are not here".into());
    }
    let asked = var.is_some();
    let dir = match var {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("..")
            .join(DEFAULT_DIR),
    };
    for f in files {
        let p = dir.join(f);
        if !p.is_file() {
            assert!(
                !asked,
                "{test} needs the displacement-mapping demo's maps and {} is missing from the \
                 folder DISPMAP_DEMO_DIR names",
                p.display()
            );
            return skip(format!(
                "the displacement-mapping demo's {} is not there (the maps live outside the \
                 repository; point DISPMAP_DEMO_DIR at them to run this test)",
                p.display()
            ));
        }
    }
    Some(dir)
}
