//! Every subcommand (info, reduce, scan, stencil, edt, cloth, cloth sweep) over a table of bad
//! inputs: missing files, directories, empty and truncated files, wrong dtypes, headers that lie,
//! non-PNG bytes under a .png name, absurd sizes, negative and non-finite numbers, unknown flags,
//! outputs in missing folders or already there, names with spaces and non-ASCII letters. Each
//! must exit non-zero with a message naming the problem and no panic, and leave existing
//! outputs as they were. Then the same paths with spaces and non-ASCII names must work.
//!
//! `GPGPU_HARDENING_BIN=/path/to/gpgpu` runs the table against another build (how the failures
//! of an earlier build were counted).

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::cli::{TempDir, p};
use ndarray::{Array1, Array2, Array4};
use ndarray_npy::write_npy;

fn bin() -> PathBuf {
    std::env::var_os("GPGPU_HARDENING_BIN")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_BIN_EXE_gpgpu")))
}

fn run(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(bin());
    c.args(args)
        .env_remove("GPGPU_ADAPTER")
        .env_remove("WGPU_BACKEND");
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().unwrap()
}

/// One row of the table: arguments, environment, and what the message must contain.
struct Case {
    args: Vec<String>,
    env: Vec<(&'static str, &'static str)>,
    needles: Vec<&'static str>,
}

fn case(args: &[&str], needles: &[&'static str]) -> Case {
    Case {
        args: args.iter().map(|s| s.to_string()).collect(),
        env: Vec::new(),
        needles: needles.to_vec(),
    }
}

/// Why a row failed, or None.
fn judge(c: &Case) -> Option<String> {
    let args: Vec<&str> = c.args.iter().map(|s| s.as_str()).collect();
    let o = run(&args, &c.env);
    let err = String::from_utf8_lossy(&o.stderr);
    let out = String::from_utf8_lossy(&o.stdout);
    if o.status.success() {
        return Some(format!("exited 0; stdout: {out}"));
    }
    if o.status.code().is_none() {
        return Some(format!("killed by a signal ({:?}): {err}", o.status));
    }
    if err.contains("panicked at") || out.contains("panicked at") {
        return Some(format!("panicked: {err}"));
    }
    for n in &c.needles {
        if !err.contains(n) {
            return Some(format!("{n:?} not in the message: {err}"));
        }
    }
    None
}

struct Fixtures {
    d: TempDir,
}

impl Fixtures {
    fn new(name: &str) -> Self {
        let d = TempDir::new(&format!("bad input {name} ü"));
        // A folder with a space and non-ASCII letters in its name holds every fixture.
        let f = Fixtures { d };
        write_npy(f.at("good.npy"), &Array1::from(vec![1.5f32, -2.0, 4.25])).unwrap();
        write_npy(f.at("ints.npy"), &Array1::from(vec![1i32, 2, 3])).unwrap();
        write_npy(f.at("big64.npy"), &Array1::from(vec![1i64, 1 << 40])).unwrap();
        write_npy(f.at("zero-len.npy"), &Array1::<f32>::zeros(0)).unwrap();
        write_npy(f.at("mask.npy"), &Array2::<u8>::ones((4, 6))).unwrap();
        let mut seeded = Array2::<u8>::ones((4, 6));
        seeded[[1, 2]] = 0;
        write_npy(f.at("seeded.npy"), &seeded).unwrap();
        write_npy(f.at("mask4d.npy"), &Array4::<u8>::ones((2, 2, 2, 2))).unwrap();
        write_npy(f.at("field.npy"), &Array2::<f32>::zeros((3, 5))).unwrap();
        std::fs::write(f.at("empty.npy"), b"").unwrap();
        std::fs::write(f.at("empty.png"), b"").unwrap();
        std::fs::write(f.at("text.npy"), b"just some text\n").unwrap();
        std::fs::write(f.at("text.png"), b"this is not a PNG at all").unwrap();
        std::fs::write(f.at("fake header.png"), b"\x89PNG\r\n\x1a\nshort").unwrap();
        let good = std::fs::read(f.at("good.npy")).unwrap();
        std::fs::write(f.at("truncated.npy"), &good[..good.len() - 5]).unwrap();
        std::fs::write(f.at("header-only.npy"), &good[..good.len() - 12]).unwrap();
        std::fs::write(f.at("lying.npy"), lie(&good, "(3,)", "(1000000000000,)")).unwrap();
        // A dtype NumPy has and no command takes: unicode strings of one character.
        std::fs::write(f.at("strings.npy"), lie(&good, "<f4", "<U1")).unwrap();
        let mut zero = Vec::new();
        ndarray::Array3::<f32>::zeros((1, 0, 3))
            .write_npy_to(&mut zero)
            .unwrap();
        std::fs::write(
            f.at("zero-huge.npy"),
            lie(
                &zero,
                "(1, 0, 3)",
                "(0, 4611686018427387904, 4611686018427387904)",
            ),
        )
        .unwrap();
        let mut mask = Vec::new();
        Array2::<u8>::ones((4, 6)).write_npy_to(&mut mask).unwrap();
        std::fs::write(
            f.at("lying mask.npy"),
            lie(&mask, "(4, 6)", "(400000, 600000)"),
        )
        .unwrap();
        std::fs::write(f.at("huge.png"), huge_png()).unwrap();
        std::fs::create_dir_all(f.at("a dir.npy")).unwrap();
        std::fs::create_dir_all(f.at("a dir.png")).unwrap();
        std::fs::create_dir_all(f.at("scene dir.toml")).unwrap();
        std::fs::create_dir_all(f.at("full")).unwrap();
        std::fs::write(f.at("full/keep.txt"), b"keep").unwrap();
        std::fs::write(f.at("exists.npy"), b"precious").unwrap();
        std::fs::write(f.at("a file"), b"precious").unwrap();
        std::fs::write(f.at("empty.toml"), b"").unwrap();
        std::fs::write(f.at("syntax.toml"), b"[cloth\nwidth = 4\n").unwrap();
        let scene = |k: &str, v: &str| {
            let base = cloth::Scene::builtin_source("hang").unwrap();
            let mut out = String::new();
            for line in base.lines() {
                if line.trim_start().starts_with(&format!("{k} =")) {
                    out.push_str(&format!("{k} = {v}\n"));
                } else {
                    out.push_str(line);
                    out.push('\n');
                }
            }
            assert_ne!(out, format!("{base}\n"), "hang.toml has no {k}");
            out
        };
        std::fs::write(f.at("nan spacing.toml"), scene("spacing", "nan")).unwrap();
        std::fs::write(f.at("inf mass.toml"), scene("mass", "inf")).unwrap();
        std::fs::write(f.at("huge width.toml"), scene("width", "100000")).unwrap();
        std::fs::write(f.at("negative dt.toml"), scene("dt", "-0.01")).unwrap();
        std::fs::write(f.at("big dt.toml"), scene("dt", "1e39")).unwrap();
        f
    }

    fn at(&self, name: &str) -> PathBuf {
        self.d.path(name)
    }

    fn s(&self, name: &str) -> String {
        p(&self.at(name)).to_string()
    }
}

/// `npy` with `from` in its header replaced by `to` (the header length field follows).
fn lie(npy: &[u8], from: &str, to: &str) -> Vec<u8> {
    let at = npy
        .windows(from.len())
        .position(|w| w == from.as_bytes())
        .unwrap();
    let mut b = npy.to_vec();
    b.splice(at..at + from.len(), to.bytes());
    let hlen = u16::from_le_bytes([b[8], b[9]]) as usize + to.len() - from.len();
    b[8..10].copy_from_slice(&(hlen as u16).to_le_bytes());
    b
}

trait WriteTo {
    fn write_npy_to(&self, out: &mut Vec<u8>) -> Result<(), ndarray_npy::WriteNpyError>;
}

impl<A: ndarray_npy::WritableElement, D: ndarray::Dimension> WriteTo for ndarray::Array<A, D> {
    fn write_npy_to(&self, out: &mut Vec<u8>) -> Result<(), ndarray_npy::WriteNpyError> {
        use ndarray_npy::WriteNpyExt;
        self.write_npy(out)
    }
}

/// A valid-CRC PNG whose header claims 100000 x 100000 pixels, with a few bytes of data.
fn huge_png() -> Vec<u8> {
    let mut b = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut chunk = |kind: &[u8], data: &[u8]| {
        b.extend((data.len() as u32).to_be_bytes());
        let mut body = kind.to_vec();
        body.extend(data);
        b.extend(&body);
        b.extend(crc32fast::hash(&body).to_be_bytes());
    };
    let mut ihdr = Vec::new();
    ihdr.extend(100_000u32.to_be_bytes());
    ihdr.extend(100_000u32.to_be_bytes());
    ihdr.extend([1, 0, 0, 0, 0]); // 1-bit greyscale
    chunk(b"IHDR", &ihdr);
    chunk(b"IDAT", &[0x78, 0x9c, 0x63, 0, 0, 0, 1, 0, 1]);
    chunk(b"IEND", &[]);
    b
}

fn table(f: &Fixtures) -> Vec<Case> {
    let s = |n: &str| f.s(n);
    let out = s("out.npy");
    let o = out.as_str();
    let missing_dir = s("no such dir/out.npy");
    let md = missing_dir.as_str();
    let cloth_out = s("cloth out");
    let co = cloth_out.as_str();
    let mut t = vec![
        // info
        case(&["info", "--nope"], &["--nope"]),
        Case {
            env: vec![("WGPU_BACKEND", "bogus")],
            ..case(&["info"], &["WGPU_BACKEND", "bogus"])
        },
        Case {
            env: vec![("GPGPU_ADAPTER", "no such adapter 9000")],
            ..case(&["info", "--json"], &["no such adapter 9000"])
        },
        // reduce
        case(&["reduce"], &["--op"]),
        Case {
            env: vec![("GPGPU_REDUCE_TUNING", "items=0")],
            ..case(
                &["reduce", "--op", "sum", &s("good.npy")],
                &["reduce tuning", "items=0"],
            )
        },
        case(&["reduce", "--op", "sum"], &["<INPUT>"]),
        case(&["reduce", "--op", "median", &s("good.npy")], &["median"]),
        case(
            &["reduce", "--op", "sum", "--mode", "slow", &s("good.npy")],
            &["slow"],
        ),
        case(
            &["reduce", "--op", "sum", "--nope", &s("good.npy")],
            &["--nope"],
        ),
        case(
            &["reduce", "--op", "sum", &s("missing é.npy")],
            &["missing é.npy", "no such file"],
        ),
        case(
            &["reduce", "--op", "sum", &s("a dir.npy")],
            &["a dir.npy", "directory"],
        ),
        case(
            &["reduce", "--op", "sum", &s("empty.npy")],
            &["empty.npy", "empty file"],
        ),
        case(
            &["reduce", "--op", "sum", &s("truncated.npy")],
            &["truncated.npy", "truncated"],
        ),
        case(
            &["reduce", "--op", "max", &s("header-only.npy")],
            &["header-only.npy", "truncated"],
        ),
        case(
            &["reduce", "--op", "min", &s("text.npy")],
            &["text.npy", "not an NPY file"],
        ),
        case(
            &["reduce", "--op", "min", &s("text.png")],
            &["text.png", "not an NPY file"],
        ),
        case(
            &["reduce", "--op", "sum", &s("lying.npy")],
            &["lying.npy", "1000000000000"],
        ),
        case(
            &["reduce", "--op", "sum", &s("zero-huge.npy")],
            &["zero-huge.npy", "too large"],
        ),
        case(
            &["reduce", "--op", "sum", &s("strings.npy")],
            &["strings.npy", "unsupported dtype", "<U1", "float64"],
        ),
        case(
            &["reduce", "--op", "sumsq", &s("big64.npy")],
            &["big64.npy", "index 1", "int32"],
        ),
        case(
            &["reduce", "--op", "argmin", &s("zero-len.npy")],
            &["zero-len.npy", "empty"],
        ),
        // scan
        case(&["scan", &s("good.npy")], &["--out"]),
        Case {
            env: vec![("GPGPU_SCAN_TUNING", "items=99")],
            ..case(
                &["scan", &s("ints.npy"), "--out", o],
                &["scan tuning", "items=99"],
            )
        },
        case(
            &["scan", &s("missing.npy"), "--out", o],
            &["missing.npy", "no such file"],
        ),
        case(
            &["scan", &s("a dir.npy"), "--out", o],
            &["a dir.npy", "directory"],
        ),
        case(
            &["scan", &s("empty.npy"), "--out", o],
            &["empty.npy", "empty file"],
        ),
        case(&["scan", &s("truncated.npy"), "--out", o], &["truncated"]),
        case(
            &["scan", &s("lying.npy"), "--out", o],
            &["lying.npy", "truncated"],
        ),
        case(&["scan", &s("zero-huge.npy"), "--out", o], &["too large"]),
        case(
            &["scan", &s("strings.npy"), "--out", o],
            &["unsupported dtype"],
        ),
        case(
            &["scan", &s("big64.npy"), "--out", o],
            &["big64.npy", "index 1", "int32"],
        ),
        case(
            &["scan", &s("good.npy"), "--out", md],
            &["no such dir", "does not exist"],
        ),
        case(
            &["scan", &s("good.npy"), "--out", &s("exists.npy")],
            &["exists.npy", "--force"],
        ),
        case(
            &["scan", &s("good.npy"), "--out", &s("a dir.npy")],
            &["a dir.npy", "directory"],
        ),
        case(
            &["scan", &s("good.npy"), "--out", o, "--exclusive"],
            &["--exclusive"],
        ),
        // stencil
        case(&["stencil", "--steps", "1", "--out", o], &["--size"]),
        case(
            &["stencil", "--size", "0x0", "--steps", "1", "--out", o],
            &["0x0", "at least 1"],
        ),
        case(
            &[
                "stencil",
                "--size",
                "100000x100000",
                "--steps",
                "1",
                "--out",
                o,
            ],
            &["100000x100000"],
        ),
        case(
            &[
                "stencil",
                "--size",
                "60000x60000",
                "--steps",
                "1",
                "--out",
                o,
            ],
            &["60000x60000", "max_"],
        ),
        case(
            &["stencil", "--size=-5x4", "--steps", "1", "--out", o],
            &["-5x4"],
        ),
        case(
            &["stencil", "--size", "16by9", "--steps", "1", "--out", o],
            &["16by9"],
        ),
        case(
            &["stencil", "--size", "4x4", "--steps=-1", "--out", o],
            &["-1"],
        ),
        case(
            &["stencil", "--size", "4x4", "--steps", "nan", "--out", o],
            &["nan"],
        ),
        case(
            &[
                "stencil",
                "--size",
                "4x4",
                "--steps",
                "99999999999",
                "--out",
                o,
            ],
            &["99999999999"],
        ),
        case(
            &[
                "stencil", "--size", "4x4", "--steps", "1", "--alpha", "nan", "--out", o,
            ],
            &["nan", "finite"],
        ),
        case(
            &[
                "stencil", "--size", "4x4", "--steps", "1", "--alpha", "inf", "--out", o,
            ],
            &["inf", "finite"],
        ),
        case(
            &[
                "stencil",
                "--size",
                "4x4",
                "--steps",
                "1",
                "--boundary",
                "fixed",
                "--value",
                "NaN",
                "--out",
                o,
            ],
            &["NaN", "finite"],
        ),
        case(
            &[
                "stencil",
                "--size",
                "4x4",
                "--steps",
                "1",
                "--boundary",
                "sideways",
                "--out",
                o,
            ],
            &["sideways"],
        ),
        case(
            &[
                "stencil", "--size", "4x4", "--steps", "1", "--jacobi", "--alpha", "0.1", "--out",
                o,
            ],
            &["--alpha"],
        ),
        case(
            &[
                "stencil",
                "--size",
                "4x4",
                "--steps",
                "1",
                "--init",
                &s("missing.npy"),
                "--out",
                o,
            ],
            &["missing.npy", "no such file"],
        ),
        case(
            &[
                "stencil",
                "--size",
                "4x4",
                "--steps",
                "1",
                "--init",
                &s("field.npy"),
                "--out",
                o,
            ],
            &["field.npy", "(4, 4)"],
        ),
        case(
            &[
                "stencil",
                "--size",
                "4x4",
                "--steps",
                "1",
                "--init",
                &s("ints.npy"),
                "--out",
                o,
            ],
            &["ints.npy", "unsupported dtype"],
        ),
        case(
            &[
                "stencil",
                "--size",
                "4x4",
                "--steps",
                "1",
                "--init",
                &s("lying.npy"),
                "--out",
                o,
            ],
            &["lying.npy", "truncated"],
        ),
        case(
            &[
                "stencil",
                "--size",
                "4x4",
                "--steps",
                "1",
                "--init",
                &s("empty.npy"),
                "--out",
                o,
            ],
            &["empty.npy", "empty file"],
        ),
        case(
            &["stencil", "--size", "4x4", "--steps", "1", "--out", md],
            &["does not exist"],
        ),
        case(
            &[
                "stencil",
                "--size",
                "4x4",
                "--steps",
                "1",
                "--out",
                &s("exists.npy"),
            ],
            &["exists.npy", "already exists"],
        ),
        // edt
        case(&["edt", &s("mask.npy")], &["--out"]),
        Case {
            env: vec![("GPGPU_EDT_TUNING", "band=0")],
            ..case(
                &["edt", &s("seeded.npy"), "--out", o],
                &["edt tuning", "band=0"],
            )
        },
        case(
            &["edt", &s("missing.npy"), "--out", o],
            &["missing.npy", "no such file"],
        ),
        case(
            &["edt", &s("missing ü.png"), "--out", o],
            &["missing ü.png", "no such file"],
        ),
        case(
            &["edt", &s("a dir.npy"), "--out", o],
            &["a dir.npy", "directory"],
        ),
        case(
            &["edt", &s("a dir.png"), "--out", o],
            &["a dir.png", "directory"],
        ),
        case(
            &["edt", &s("empty.npy"), "--out", o],
            &["empty.npy", "empty file"],
        ),
        case(
            &["edt", &s("empty.png"), "--out", o],
            &["empty.png", "not a readable PNG"],
        ),
        case(
            &["edt", &s("text.png"), "--out", o],
            &["text.png", "not a readable PNG"],
        ),
        case(
            &["edt", &s("fake header.png"), "--out", o],
            &["fake header.png", "not a readable PNG"],
        ),
        case(
            &["edt", &s("huge.png"), "--out", o],
            &["huge.png", "100000x100000"],
        ),
        case(&["edt", &s("truncated.npy"), "--out", o], &["truncated"]),
        case(
            &["edt", &s("strings.npy"), "--out", o],
            &["strings.npy", "unsupported dtype"],
        ),
        case(
            &["edt", &s("lying mask.npy"), "--out", o],
            &["lying mask.npy", "truncated"],
        ),
        case(&["edt", &s("mask4d.npy"), "--out", o], &["4 axes"]),
        case(&["edt", &s("good.txt"), "--out", o], &[".png or .npy"]),
        case(
            &["edt", &s("mask.npy"), "--sampling", "nan,1", "--out", o],
            &["sampling", "NaN"],
        ),
        case(
            &["edt", &s("mask.npy"), "--sampling", "1,inf", "--out", o],
            &["sampling", "inf"],
        ),
        case(
            &["edt", &s("mask.npy"), "--sampling", "0,1", "--out", o],
            &["sampling"],
        ),
        case(
            &["edt", &s("seeded.npy"), "--sampling", "1e-30,1", "--out", o],
            &["sampling", "underflow"],
        ),
        case(
            &["edt", &s("seeded.npy"), "--sampling", "1e30,1", "--out", o],
            &["sampling", "overflow"],
        ),
        case(
            &["edt", &s("mask.npy"), "--sampling", "1,x", "--out", o],
            &["\"x\" is not a number"],
        ),
        case(
            &["edt", &s("mask.npy"), "--max-distance=-1", "--out", o],
            &["max_distance", "-1"],
        ),
        case(
            &["edt", &s("mask.npy"), "--max-distance", "nan", "--out", o],
            &["max_distance", "NaN"],
        ),
        case(
            &["edt", &s("mask.npy"), "--method", "fast", "--out", o],
            &["fast"],
        ),
        case(
            &["edt", &s("mask.npy"), "--wrap", "q", "--out", o],
            &["--wrap", "q"],
        ),
        case(
            &["edt", &s("mask.npy"), "--out", md],
            &["no such dir", "does not exist"],
        ),
        case(
            &["edt", &s("mask.npy"), "--out", &s("exists.npy")],
            &["exists.npy", "--force"],
        ),
        case(
            &["edt", &s("mask.npy"), "--out", &s("a dir.npy"), "--force"],
            &["a dir.npy", "directory"],
        ),
        case(
            &["edt", &s("mask.npy"), "--out", o, "--features", md],
            &["does not exist"],
        ),
        case(
            &["edt", &s("mask.npy"), "--out", o, "--features", o],
            &["same file"],
        ),
        // cloth
        case(&["cloth", "--scene", "drape"], &["--out"]),
        case(
            &["cloth", &s("missing scene é.toml"), "--out", co],
            &["missing scene é.toml"],
        ),
        case(
            &["cloth", &s("scene dir.toml"), "--out", co],
            &["scene dir.toml"],
        ),
        case(
            &["cloth", &s("empty.toml"), "--out", co],
            &["empty.toml", "cloth"],
        ),
        case(
            &["cloth", &s("syntax.toml"), "--out", co],
            &["syntax.toml", "line 1"],
        ),
        case(
            &["cloth", &s("nan spacing.toml"), "--out", co],
            &["nan spacing.toml", "spacing"],
        ),
        case(
            &["cloth", &s("inf mass.toml"), "--out", co],
            &["inf mass.toml", "mass"],
        ),
        case(
            &["cloth", &s("huge width.toml"), "--out", co],
            &["huge width.toml", "width"],
        ),
        case(
            &["cloth", &s("negative dt.toml"), "--out", co],
            &["negative dt.toml", "dt"],
        ),
        case(
            &["cloth", &s("big dt.toml"), "--out", co],
            &["big dt.toml", "dt"],
        ),
        case(
            &["cloth", "--scene", "nosuch", "--out", co],
            &["nosuch", "drape"],
        ),
        case(&["cloth", "--size", "0x0", "--out", co], &["0x0"]),
        case(
            &["cloth", "--size", "100000x100000", "--out", co],
            &["100000x100000"],
        ),
        case(&["cloth", "--size", "1x1", "--out", co], &["1x1"]),
        case(&["cloth", "--frames", "0", "--out", co], &["--frames"]),
        case(&["cloth", "--frames=-3", "--out", co], &["-3"]),
        case(&["cloth", "--frames", "nan", "--out", co], &["nan"]),
        case(&["cloth", "--substeps", "0", "--out", co], &["--substeps"]),
        case(&["cloth", "--substeps", "100000", "--out", co], &["100000"]),
        case(&["cloth", "--iterations", "NaN", "--out", co], &["NaN"]),
        case(&["cloth", "--solver", "magic", "--out", co], &["magic"]),
        case(&["cloth", "--every", "0", "--out", co], &["--every"]),
        case(&["cloth", "--format", "stl", "--out", co], &["stl"]),
        case(&["cloth", "--nope", "--out", co], &["--nope"]),
        case(
            &["cloth", "--out", &s("a file")],
            &["a file", "not a folder"],
        ),
        case(
            &["cloth", "--frames", "1", "--out", &s("full")],
            &["full", "not empty", "--force"],
        ),
        // cloth sweep
        case(&["cloth", "sweep"], &["--out"]),
        case(
            &["cloth", "sweep", "--scene", "nosuch", "--out", co],
            &["nosuch"],
        ),
        case(
            &[
                "cloth",
                "sweep",
                "--scene",
                &s("nan spacing.toml"),
                "--out",
                co,
            ],
            &["nan spacing.toml", "spacing"],
        ),
        case(
            &["cloth", "sweep", "--substeps", "0,2", "--out", co],
            &["--substeps"],
        ),
        case(
            &["cloth", "sweep", "--iterations", "1,,2", "--out", co],
            &["--iterations"],
        ),
        case(
            &["cloth", "sweep", "--solver", "jacobi,magic", "--out", co],
            &["magic"],
        ),
        case(&["cloth", "sweep", "--size", "0x0", "--out", co], &["0x0"]),
        case(
            &["cloth", "sweep", "--reference", "0x4", "--out", co],
            &["0x4"],
        ),
        case(
            &["cloth", "sweep", "--reference", "64", "--out", co],
            &["64"],
        ),
        case(
            &["cloth", "sweep", "--frames", "0", "--out", co],
            &["--frames"],
        ),
        case(
            &["cloth", "sweep", "--out", &s("a file")],
            &["a file", "not a folder"],
        ),
        case(
            &["cloth", "sweep", "--out", &s("full")],
            &["full", "not empty"],
        ),
    ];
    // Bare subcommands and help-less misuse.
    t.push(case(&["nosuchcommand"], &["nosuchcommand"]));
    t.push(case(&[], &["Usage"]));
    t
}

#[test]
fn every_subcommand_refuses_bad_input_cleanly() {
    let f = Fixtures::new("table");
    let t = table(&f);
    let mut failures = Vec::new();
    for c in &t {
        let mut why = judge(c);
        // A row that wrote an output failed too; remove it so that it cannot mask later rows.
        if f.at("out.npy").exists() {
            let _ = std::fs::remove_file(f.at("out.npy"));
            why.get_or_insert_with(|| "wrote out.npy".into());
        }
        if f.at("cloth out").exists() {
            let _ = std::fs::remove_dir_all(f.at("cloth out"));
            why.get_or_insert_with(|| "created cloth out".into());
        }
        if let Some(why) = why {
            failures.push(format!("gpgpu {}: {why}", c.args.join(" ")));
        }
    }
    eprintln!(
        "bad-input table: {} inputs tried, {} failed",
        t.len(),
        failures.len()
    );
    for f in &failures {
        eprintln!("FAILED {f}");
    }
    // Nothing existing was touched.
    assert_eq!(std::fs::read(f.at("exists.npy")).unwrap(), b"precious");
    assert_eq!(std::fs::read(f.at("a file")).unwrap(), b"precious");
    assert_eq!(std::fs::read_dir(f.at("full")).unwrap().count(), 1);
    let stray: Vec<_> = std::fs::read_dir(f.d.dir())
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp"))
        .collect();
    assert!(stray.is_empty(), "temporary files left: {stray:?}");
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

/// Paths with spaces and non-ASCII letters work for inputs and outputs, and a second run is
/// refused without --force and replaces the output with it.
#[test]
fn paths_with_spaces_and_unicode_work() {
    let f = Fixtures::new("paths");
    let ok = |args: &[&str]| {
        let o = run(args, &[]);
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    };
    let input = f.s("good.npy");
    let out = f.s("ergebnis ß 1.npy");
    ok(&["scan", &input, "--out", &out, "--inclusive"]);
    ok(&["reduce", "--op", "sum", &out]);
    let mask_out = f.s("dist ü.npy");
    let feats = f.s("features ü.npy");
    ok(&[
        "edt",
        &f.s("mask.npy"),
        "--out",
        &mask_out,
        "--features",
        &feats,
    ]);
    let field = f.s("feld ö.npy");
    ok(&[
        "stencil",
        "--size",
        "5x3",
        "--steps",
        "3",
        "--init",
        &f.s("field.npy"),
        "--out",
        &field,
    ]);
    // A second stencil run over the same output: refused, then replaced with --force.
    let before = std::fs::read(&field).unwrap();
    let o = run(
        &["stencil", "--size", "5x3", "--steps", "3", "--out", &field],
        &[],
    );
    assert!(!o.status.success());
    assert_eq!(std::fs::read(&field).unwrap(), before);
    ok(&[
        "stencil", "--size", "5x3", "--steps", "2000", "--out", &field, "--force",
    ]);
    assert_ne!(std::fs::read(&field).unwrap(), before);
    let d = f.s("wolke é");
    ok(&[
        "cloth", "--scene", "hang", "--size", "6x5", "--frames", "3", "--cpu", "--out", &d,
    ]);
    assert!(Path::new(&d).join("stats.csv").is_file());
    let names: Vec<String> = std::fs::read_dir(f.d.dir())
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp"))
        .collect();
    assert!(names.is_empty(), "temporary files left: {names:?}");
}
