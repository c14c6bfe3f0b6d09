//! The README says what is true: its usage lines name every flag of the commands they spell out
//! in full, its examples say where the demo's height maps are, and `bench --quick`'s duration
//! is one measured figure.

mod common;

use common::cli::{gpgpu, ok};

fn readme() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap()
}

/// The usage block of "The command-line tool": one entry per command, its continuation lines
/// joined.
fn usage() -> Vec<String> {
    let text = readme();
    let section = text
        .split("## The command-line tool")
        .nth(1)
        .expect("a section \"The command-line tool\"");
    let block = section
        .split("```")
        .nth(1)
        .expect("a code block in \"The command-line tool\"");
    let mut entries: Vec<String> = Vec::new();
    for line in block.lines().filter(|l| !l.trim().is_empty()) {
        if line.starts_with("gpgpu ") {
            entries.push(line.to_string());
        } else if let Some(last) = entries.last_mut() {
            last.push(' ');
            last.push_str(line.trim());
        }
    }
    entries
}

/// The command an entry spells: the words after `gpgpu` up to the first that is not a plain
/// lowercase word (`gpgpu distmap bake [HEIGHT ...` is `distmap bake`).
fn command(entry: &str) -> Vec<&str> {
    entry
        .split_whitespace()
        .skip(1)
        .take_while(|w| !w.is_empty() && w.chars().all(|c| c.is_ascii_lowercase()))
        .collect()
}

/// The long flags a text names (words that start with `--`), sorted, once each.
fn named_flags(text: &str) -> Vec<String> {
    let mut out: Vec<String> = text
        .split(|c: char| !(c.is_ascii_alphanumeric() || c == '-'))
        .filter(|w| w.starts_with("--") && w.len() > 2 && !w.ends_with('-'))
        .map(String::from)
        .collect();
    out.sort();
    out.dedup();
    out
}

/// The long flags `gpgpu <cmd> --help` lists, but --help and --version.
fn flags(cmd: &[&str]) -> Vec<String> {
    let mut args = cmd.to_vec();
    args.push("--help");
    let help = ok(&gpgpu(&args));
    named_flags(&help)
        .into_iter()
        .filter(|w| w != "--help" && w != "--version")
        .collect()
}

/// Whether an entry leaves flags out: a `...` of its own among them (`gpgpu cloth sweep ...`,
/// `--camera ...`), not a list's tail (`--sizes N,...`).
fn abbreviated(entry: &str) -> bool {
    entry
        .split_whitespace()
        .any(|w| w.trim_matches(|c| "[]|()".contains(c)) == "...")
}

#[test]
fn usage_lines_name_every_flag_of_the_commands_they_spell_out() {
    let entries = usage();
    // These must be spelled out in full; any other entry without a `...` is checked too.
    let full = [
        "info",
        "reduce",
        "scan",
        "sort",
        "histogram",
        "stencil",
        "edt",
        "distmap bake",
        "bench",
    ];
    for f in full {
        let e = entries
            .iter()
            .find(|e| command(e).join(" ") == f)
            .unwrap_or_else(|| panic!("no usage line for gpgpu {f} in {entries:#?}"));
        assert!(
            !abbreviated(e),
            "gpgpu {f} is to be spelled out in full: {e}"
        );
    }
    for entry in entries.iter().filter(|e| !abbreviated(e)) {
        let named = named_flags(entry);
        for f in flags(&command(entry)) {
            assert!(
                named.contains(&f),
                "the README's usage line lacks {f}, which `gpgpu {} --help` lists: {entry}",
                command(entry).join(" ")
            );
        }
    }
}

#[test]
fn usage_lines_name_only_flags_that_exist() {
    for entry in usage() {
        let cmd = command(&entry);
        let known = flags(&cmd);
        for f in named_flags(&entry) {
            assert!(
                known.contains(&f),
                "the README's usage line names {f}, which `gpgpu {} --help` does not list: {entry}",
                cmd.join(" ")
            );
        }
    }
}

/// The families `gpgpu bench` knows, as its error for an unknown one lists them.
fn bench_families() -> Vec<String> {
    let o = gpgpu(&["bench", "--only", "no-such-family"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    let known = err
        .split("known: ")
        .nth(1)
        .unwrap_or_else(|| panic!("no list of known families in: {err}"));
    known
        .lines()
        .next()
        .unwrap()
        .split(',')
        .map(|f| f.trim().to_string())
        .collect()
}

#[test]
fn bench_usage_lists_every_family() {
    let entries = usage();
    let bench = entries
        .iter()
        .find(|e| command(e) == ["bench"])
        .expect("a usage line for gpgpu bench");
    let only = bench
        .split("--only ")
        .nth(1)
        .and_then(|t| t.split([' ', ']']).next())
        .expect("--only with its families");
    let listed: Vec<String> = only.split(',').map(String::from).collect();
    assert_eq!(listed, bench_families(), "{bench}");
}

/// The folder the demo-data tests look in by default, from the workspace root: the one
/// `distmap/tests/common/mod.rs` names, so that README and tests cannot drift apart.
fn demo_dir() -> String {
    let common = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/distmap/tests/common/mod.rs"
    ))
    .unwrap();
    let line = common
        .lines()
        .find(|l| l.starts_with("const DEFAULT_DIR: &str = \""))
        .expect("distmap/tests/common/mod.rs names a DEFAULT_DIR");
    // Relative to the workspace root (the tests join it to the distmap crate's parent).
    let dir = line.split('"').nth(1).unwrap();
    format!("{}/", dir.trim_end_matches('/'))
}

#[test]
fn examples_with_the_demo_maps_say_where_they_are() {
    let text = readme();
    let dir = demo_dir();
    assert!(dir.ends_with("/dispmap-demo/"), "{dir}");
    let demo = ["stone-", "text-", "fan-", "nveye-"];
    let mut seen = 0;
    let mut in_code = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            in_code = !in_code;
            continue;
        }
        if !in_code {
            continue;
        }
        for word in line.split_whitespace() {
            let name = word.rsplit('/').next().unwrap_or(word);
            // Inputs: what an example writes goes under out/.
            let input = !word.starts_with("out/");
            if input && demo.iter().any(|d| name.starts_with(d)) && name.ends_with(".png") {
                seen += 1;
                assert!(
                    word.starts_with(&dir),
                    "{word} in an example does not say where the demo's maps are ({dir}): {line}"
                );
            }
        }
    }
    assert!(seen > 0, "no example reads a demo map");
    assert!(
        text.contains(&format!("`{dir}`")) && text.contains("DISPMAP_DEMO_DIR"),
        "the README does not say where the demo's maps go ({dir})"
    );
}

/// The numbers (digits and at most one point) in `text`, in order.
fn numbers(text: &str) -> Vec<f64> {
    text.split(|c: char| !(c.is_ascii_digit() || c == '.'))
        .map(|w| w.trim_matches('.'))
        .filter(|w| !w.is_empty())
        .filter_map(|w| w.parse().ok())
        .collect()
}

#[test]
fn bench_quick_takes_one_measured_duration() {
    let text = readme();
    // The paragraph on how long --quick takes, its lines joined; its first sentence.
    let start = text
        .find("\n`--quick` runs")
        .expect("a paragraph on how long --quick takes");
    let para: String = text[start + 1..]
        .split("\n\n")
        .next()
        .unwrap()
        .replace('\n', " ");
    let claim = para.split(". ").next().unwrap();
    // One figure, not a range, and where it came from.
    assert!(
        !claim.contains(" to ") && claim.contains("measured") && claim.contains("lavapipe"),
        "{claim}"
    );
    // The run it quotes: the command's last line, as `gpgpu bench` prints it.
    let quoted = claim
        .split('`')
        .find(|q| q.starts_with("quick mode: "))
        .unwrap_or_else(|| panic!("no quoted last line of bench --quick in: {claim}"));
    let n = numbers(quoted);
    assert!(
        n.len() == 3
            && quoted.ends_with(" s")
            && quoted.contains(" cases of ")
            && quoted.contains(" families in "),
        "{quoted}"
    );
    // A run of every family there is now, not one from before a family was added.
    assert_eq!(
        n[1] as usize,
        bench_families().len(),
        "{quoted} is not a run of every family"
    );
    // The figure the sentence states ("in about N minutes" or "in about N s") is that run's.
    let about = claim
        .split("in about ")
        .nth(1)
        .unwrap_or_else(|| panic!("no \"in about N minutes\" in: {claim}"));
    let mut words = about.split_whitespace();
    let figure: f64 = words.next().and_then(|w| w.parse().ok()).expect(claim);
    let secs = match words.next() {
        Some("minutes" | "minute") => figure * 60.0,
        Some("s" | "seconds") => figure,
        other => panic!("{other:?} is not a unit of time: {claim}"),
    };
    assert!(
        (secs - n[2]).abs() <= 0.1 * n[2],
        "{claim}: about {secs} s is not the quoted {} s",
        n[2]
    );
    // And the README gives no other duration for it.
    for q in text.split('`').filter(|q| q.starts_with("quick mode: ")) {
        assert_eq!(q, quoted, "another duration of bench --quick in the README");
    }
}
