//! The stream layer's failures are errors, never panics: requests past the adapter's limits,
//! offsets that overflow, allocation until a bound or the first error, a destroyed device, and
//! the `#include` expander fuzzed with generated and mutated sources.

use std::collections::HashMap;

use gpgpu_core::shader::{Expanded, Registry};
use gpgpu_core::{Buffer, Error, KernelSpec, TexFormat, Texture};
use proptest::prelude::*;

use gpgpu_core::testing::gpu;

fn expand_includes(
    file: &str,
    src: &str,
    lib: &HashMap<String, String>,
) -> gpgpu_core::Result<Expanded> {
    Registry::from_sources(lib.clone()).expand(file, &[], src)
}

/// Case counts scale with `HARDENING_SCALE` (default 1), for long fuzzing runs by hand.
fn scaled(n: u32) -> u32 {
    std::env::var("HARDENING_SCALE")
        .ok()
        .and_then(|s| s.parse::<u32>().ok())
        .map_or(n, |k| n.saturating_mul(k.max(1)))
}

const COPY: &str = r#"
@group(0) @binding(0) var<storage, read_write> x: array<u32>;
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x < arrayLength(&x) { x[id.x] = x[id.x] + 1u; }
}
"#;

#[test]
fn buffers_past_the_limits_are_refused_with_the_limit_named() {
    let g = gpu();
    let max = Buffer::<f32>::max_len(g);
    match Buffer::<f32>::zeroed(g, max + 1) {
        Err(Error::LimitExceeded {
            limit,
            requested,
            max: m,
            ..
        }) => {
            assert!(limit.starts_with("max_"), "{limit}");
            assert!(requested > m, "{requested} <= {m}");
        }
        other => panic!("expected LimitExceeded, got {other:?}"),
    }
    // Lengths whose byte count overflows u64 are an error too, not an overflow.
    let e = Buffer::<[u32; 4]>::zeroed(g, usize::MAX).unwrap_err();
    assert!(
        matches!(e, Error::Invalid(_) | Error::LimitExceeded { .. }),
        "{e:?}"
    );
    let e = Buffer::<u8>::zeroed(g, usize::MAX).unwrap_err();
    assert!(e.to_string().contains("max_"), "{e}");
}

#[test]
fn textures_and_dispatches_past_the_limits_are_refused() {
    let g = gpu();
    let l = g.limits().clone();
    let e = Texture::new_2d(g, l.max_texture_dimension_2d + 1, 1, TexFormat::R32Float).unwrap_err();
    assert!(e.to_string().contains("max_texture_dimension_2d"), "{e}");
    let e =
        Texture::new_3d(g, 1, 1, l.max_texture_dimension_3d + 1, TexFormat::R8Unorm).unwrap_err();
    assert!(e.to_string().contains("max_texture_dimension_3d"), "{e}");
    assert!(Texture::new_2d(g, 0, 4, TexFormat::R32Float).is_err());

    let k = g
        .kernel(&KernelSpec::new("copy.wgsl", COPY, "main"))
        .unwrap();
    let buf = Buffer::<u32>::zeroed(g, 64).unwrap();
    let bind = k.bind(&[buf.binding()]).unwrap();
    let mut rec = g.recorder();
    let max = l.max_compute_workgroups_per_dimension;
    let e = rec.dispatch(&k, &[&bind], [max + 1, 1, 1]).unwrap_err();
    assert!(matches!(e, Error::LimitExceeded { .. }), "{e:?}");
    let e = rec.dispatch_1d(&k, &[&bind], u64::MAX).unwrap_err();
    assert!(
        e.to_string()
            .contains("max_compute_workgroups_per_dimension"),
        "{e}"
    );
    // The recorder stays usable after refusing.
    rec.dispatch_1d(&k, &[&bind], 64).unwrap();
    rec.run().unwrap();
    assert_eq!(buf.read_blocking().unwrap(), vec![1u32; 64]);
}

#[test]
fn offsets_that_overflow_are_errors_not_panics() {
    let g = gpu();
    let a = Buffer::<u32>::zeroed(g, 16).unwrap();
    let b = Buffer::<u32>::zeroed(g, 16).unwrap();
    assert!(matches!(
        a.write(usize::MAX, &[1, 2]),
        Err(Error::Invalid(_))
    ));
    assert!(matches!(a.write(15, &[1, 2]), Err(Error::Invalid(_))));
    assert!(a.binding_bytes(u64::MAX - 2, 8).is_err());
    assert!(a.binding_bytes(0, 0).is_err());
    assert!(a.binding_range(8, 4).is_err());
    assert!(a.binding_range(0, 17).is_err());
    let mut rec = g.recorder();
    assert!(rec.copy_range(&a, usize::MAX, &b, 0, 2).is_err());
    assert!(rec.copy_range(&a, 0, &b, usize::MAX - 1, 4).is_err());
    assert!(rec.copy_range(&a, 0, &b, 0, usize::MAX).is_err());
    let k = g
        .kernel(&KernelSpec::new("copy.wgsl", COPY, "main"))
        .unwrap();
    let bind = k.bind(&[a.binding()]).unwrap();
    assert!(rec.dispatch_indirect(&k, &[&bind], &a, usize::MAX).is_err());
    assert!(rec.dispatch_indirect(&k, &[&bind], &a, 14).is_err());
    // Wrong binding counts and kinds are refused before wgpu sees them.
    assert!(k.bind(&[a.binding(), b.binding()]).is_err());
    assert!(k.bind(&[]).is_err());
    rec.run().unwrap();
}

/// Allocates 128 MiB buffers until 2 GiB are held or the first error: every failure must be a
/// clean `Error` (out of memory or a limit), and the device must still work afterwards. On a
/// machine with plenty of host memory (lavapipe) the bound is reached first.
#[test]
fn allocating_until_a_bound_or_the_first_error_is_clean() {
    let g = gpu();
    let each = (128usize << 20).min(Buffer::<u32>::max_len(g) * 4) / 4;
    let mut held = Vec::new();
    let mut total = 0usize;
    let mut failure = None;
    while total < 2usize << 30 {
        match Buffer::<u32>::zeroed(g, each) {
            Ok(b) => {
                total += each * 4;
                held.push(b);
            }
            Err(e) => {
                failure = Some(e);
                break;
            }
        }
    }
    if let Some(e) = &failure {
        assert!(
            matches!(
                e,
                Error::OutOfMemory(_) | Error::LimitExceeded { .. } | Error::Internal(_)
            ),
            "allocation failure should be out-of-memory, got {e:?}"
        );
    }
    eprintln!(
        "held {} MiB in {} buffers; stopped by {}",
        total >> 20,
        held.len(),
        failure.map_or("the bound".to_string(), |e| e.to_string())
    );
    // Touch one of them so the allocation is real, then free everything and check the device.
    if let Some(b) = held.last() {
        b.write(each - 4, &[7, 8, 9, 10]).unwrap();
    }
    drop(held);
    let b = Buffer::from_slice(g, &[1u32, 2, 3]).unwrap();
    assert_eq!(b.read_blocking().unwrap(), vec![1, 2, 3]);
}

/// A destroyed device (the closest a test can get to a lost one) is reported as an error by the
/// next call, never as a panic.
#[test]
fn a_destroyed_device_is_reported_by_the_next_call() {
    // A Gpu of its own: this test destroys its device.
    let g = gpgpu_core::testing::new_gpu();
    let b = Buffer::from_slice(&g, &[1u32, 2, 3, 4]).unwrap();
    g.device().destroy();
    let _ = g.device().poll(gpgpu_core::wgpu::PollType::Poll);
    let read = b.read_blocking();
    let alloc = Buffer::<u32>::zeroed(&g, 16);
    let check = g.check();
    eprintln!("after destroy: read {read:?}, alloc {alloc:?}, check {check:?}");
    for (what, r) in [
        ("read", read.err()),
        ("alloc", alloc.err()),
        ("check", check.err()),
    ] {
        match r {
            Some(Error::DeviceLost(_)) => {}
            other => panic!("{what} after destroy: expected DeviceLost, got {other:?}"),
        }
    }
}

// ---- `#include` expansion, fuzzed -------------------------------------------------------------

/// One generated source line: plain WGSL-ish text, a directive (to a known, unknown or malformed
/// name) or noise (unicode, CR, a lone `#include`).
fn line() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => "[a-z ;(){}=0-9]{0,24}".prop_map(|s| s),
        3 => (0usize..6).prop_map(|i| format!("#include \"inc{i}\"")),
        1 => (0usize..6).prop_map(|i| format!("   #include <inc{i}>  ")),
        1 => "#include[ \"<>a-z]{0,6}",
        1 => "[é€𝄞\r\t #\"]{0,8}",
        1 => Just("#include \"\"".to_string()),
    ]
}

fn source() -> impl Strategy<Value = String> {
    prop::collection::vec(line(), 0..12).prop_map(|v| v.join("\n"))
}

/// The text of line `n` (1-based) of `src`, as `str::lines` splits it.
fn line_of(src: &str, n: u32) -> Option<&str> {
    src.lines().nth(n.checked_sub(1)? as usize)
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: scaled(512),
        failure_persistence: None,
        // A fixed seed, so CI runs the same cases every time; HARDENING_SEED picks others.
        rng_seed: proptest::test_runner::RngSeed::Fixed(
            std::env::var("HARDENING_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(0x3c6e_f372),
        ),
        ..ProptestConfig::default()
    })]

    /// Whatever the sources, expansion returns: on success every output line maps back to the
    /// line it came from (directives become empty lines), each library file is pulled in at most
    /// once; on failure the error is an `Include` error that names a real file and line.
    #[test]
    fn include_expansion_never_panics_and_maps_every_line(
        main in source(),
        libs in prop::collection::vec(source(), 0..6),
    ) {
        let lib: HashMap<String, String> =
            libs.iter().enumerate().map(|(i, s)| (format!("inc{i}"), s.clone())).collect();
        match expand_includes("main.wgsl", &main, &lib) {
            Ok(e) => {
                let out: Vec<&str> = e.source.lines().collect();
                prop_assert_eq!(out.len(), e.lines.len());
                for (i, text) in out.iter().enumerate() {
                    let (file, n) = e.origin(i as u32 + 1);
                    let src = if file == "main.wgsl" { main.as_str() } else { lib[&file].as_str() };
                    let orig = line_of(src, n);
                    prop_assert!(orig.is_some(), "line {} of {} does not exist", n, file);
                    let orig = orig.unwrap();
                    let orig = orig.trim_end_matches('\r');
                    if orig.trim_start().starts_with("#include") {
                        prop_assert_eq!(*text, "");
                    } else {
                        prop_assert_eq!(*text, orig);
                    }
                }
                // Each library file contributes its first line at most once.
                for name in lib.keys() {
                    let starts = e.lines.iter().filter(|(f, n)| f == name && *n == 1).count();
                    prop_assert!(starts <= 1, "{} expanded {} times", name, starts);
                }
            }
            Err(Error::Include { file, line, message }) => {
                prop_assert!(!message.is_empty());
                let src = if file == "main.wgsl" { Some(main.as_str()) } else { lib.get(&file).map(|s| s.as_str()) };
                prop_assert!(src.is_some(), "error names unknown file {}", file);
                let l = line_of(src.unwrap(), line);
                prop_assert!(l.is_some_and(|l| l.trim_start().starts_with("#include")),
                    "error at {}:{} is not a directive", file, line);
            }
            Err(other) => prop_assert!(false, "unexpected error kind {:?}", other),
        }
    }

    /// Arbitrary bytes (as lossy UTF-8) never make the expander panic.
    #[test]
    fn include_expansion_survives_arbitrary_text(bytes in prop::collection::vec(any::<u8>(), 0..512)) {
        let text = String::from_utf8_lossy(&bytes).into_owned();
        let mut lib = HashMap::new();
        lib.insert("inc0".to_string(), text.clone());
        let _ = expand_includes("main.wgsl", &text, &lib);
        let _ = expand_includes("main.wgsl", &format!("#include \"inc0\"\n{text}"), &lib);
    }
}

/// Regression: carriage returns left at the end of a line (a lone one at the end of the file, or
/// one before a CRLF) went into the expansion, so that re-splitting it gave other lines.
#[test]
fn trailing_carriage_returns_do_not_reach_the_expansion() {
    let e = expand_includes("m", "a\r\r\nb\r", &HashMap::new()).unwrap();
    assert_eq!(e.source, "a\nb\n");
    assert_eq!(e.lines, vec![("m".to_string(), 1), ("m".to_string(), 2)]);
}

#[test]
fn include_cycles_and_deep_chains_terminate() {
    // A chain deeper than the limit is an error naming the depth; a cycle is cut by include-once.
    let mut lib = HashMap::new();
    for i in 0..40 {
        lib.insert(
            format!("d{i}"),
            format!("#include \"d{}\"\nfn f{i}() {{}}", i + 1),
        );
    }
    lib.insert("d40".into(), "fn end() {}".into());
    let e = expand_includes("main", "#include \"d0\"", &lib).unwrap_err();
    assert!(e.to_string().contains("deeper than"), "{e}");
    let mut cyc = HashMap::new();
    cyc.insert("a".to_string(), "#include \"a\"\nfn a() {}".to_string());
    let e = expand_includes("main", "#include \"a\"\n#include \"a\"", &cyc).unwrap();
    assert_eq!(e.source.matches("fn a()").count(), 1);
}
