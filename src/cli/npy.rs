//! NPY arrays in and out, for the commands that read or write them (reduce, scan, stencil, edt): dtype dispatch, clear errors naming the file,
//! and outputs written whole through [`gpgpu_core::fsutil`] (never over an existing file unless
//! forced).

use std::path::Path;

use gpgpu_core::fsutil::{self, Overwrite};
use ndarray::{ArrayD, ArrayView, Dimension};
use ndarray_npy::{ReadNpyError, ReadNpyExt, WritableElement, WriteNpyExt};

use crate::cli::error::CliResult;
use crate::cli::files;

/// An NPY array of any NumPy numeric dtype or bool (the one dtype dispatch, in
/// [`distmap::npy`]).
pub use distmap::npy::AnyArray as NpyArray;

/// The elements of `a` in C (row-major) order, whatever the file's order.
pub fn flat<T: Copy>(a: &ArrayD<T>) -> Vec<T> {
    match a.as_slice() {
        Some(s) => s.to_vec(),
        None => a.iter().copied().collect(),
    }
}

fn read_as<T: ndarray_npy::ReadableElement>(bytes: &[u8]) -> Result<ArrayD<T>, ReadNpyError> {
    ArrayD::<T>::read_npy(bytes)
}

pub use distmap::npy::check_claim;

/// Reads a file and checks its NPY header ([`check_claim`]); errors name the file.
pub fn read_checked(path: &Path) -> CliResult<Vec<u8>> {
    let bytes = files::read_file(path)?;
    check_claim(&bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(bytes)
}

/// Explains a read error in terms of the file.
fn explain(path: &Path, e: ReadNpyError) -> String {
    let p = path.display();
    match e {
        ReadNpyError::Io(io) if io.kind() == std::io::ErrorKind::NotFound => {
            format!("{p}: no such file")
        }
        ReadNpyError::Io(io) => format!("{p}: cannot read: {io}"),
        ReadNpyError::ParseHeader(h) => format!("{p}: not an NPY file ({h})"),
        ReadNpyError::MissingData => {
            format!("{p}: truncated NPY file: the data is shorter than its header says")
        }
        ReadNpyError::ExtraBytes(n) => {
            format!("{p}: malformed NPY file: {n} bytes past the end of the data")
        }
        other => format!("{p}: cannot read as NPY: {other}"),
    }
}

/// Reads an NPY file of any numeric dtype or bool.
pub fn read_any(path: &Path) -> CliResult<NpyArray> {
    let bytes = read_checked(path)?;
    distmap::npy::read_any(&bytes).map_err(|e| match e {
        ReadNpyError::WrongDescriptor(d) => format!(
            "{}: unsupported dtype {d} (supported: {})",
            path.display(),
            distmap::npy::DTYPES
        )
        .into(),
        e => explain(path, e).into(),
    })
}

/// Reads an NPY file that must hold float32.
pub fn read_f32(path: &Path) -> CliResult<ArrayD<f32>> {
    let bytes = read_checked(path)?;
    match read_as::<f32>(&bytes) {
        Ok(a) => Ok(a),
        Err(ReadNpyError::WrongDescriptor(d)) => Err(format!(
            "{}: unsupported dtype {d} (this needs float32)",
            path.display()
        )
        .into()),
        Err(e) => Err(explain(path, e).into()),
    }
}

/// Writes `a` to `out` whole ([`gpgpu_core::fsutil`]): a reader never sees a half-written
/// file, and an existing `out` is replaced only when `force` is set, even one that appears while
/// the array is being written.
pub fn write_atomic<A: WritableElement, D: Dimension>(
    out: &Path,
    a: ArrayView<'_, A, D>,
    force: bool,
) -> CliResult<()> {
    files::check_output(out, force)?;
    fsutil::write_atomic_with(out, Overwrite::forced(force), |w| {
        a.write_npy(w).map_err(std::io::Error::other)
    })
    .map_err(|e| format!("{}: cannot write: {e}", out.display()).into())
}

/// The values of an integer or bool array as `U`, exactly (`None` for a float array): the first
/// element `U` cannot hold is an error naming its index and `range`, what `U` holds in words.
pub fn exact_ints<U: TryFrom<i128>>(
    path: &Path,
    a: &NpyArray,
    range: &str,
) -> CliResult<Option<Vec<U>>> {
    let conv = |(i, v): (usize, i128)| {
        U::try_from(v).map_err(|_| -> Box<dyn std::error::Error> {
            format!("{}: element {i} is {v}, outside {range}", path.display()).into()
        })
    };
    macro_rules! each {
        ($x:expr) => {
            $x.iter()
                .map(|&v| i128::from(v))
                .enumerate()
                .map(conv)
                .collect::<CliResult<Vec<U>>>()
                .map(Some)
        };
    }
    match a {
        NpyArray::Bool(x) => each!(x),
        NpyArray::I8(x) => each!(x),
        NpyArray::I16(x) => each!(x),
        NpyArray::I32(x) => each!(x),
        NpyArray::I64(x) => each!(x),
        NpyArray::U8(x) => each!(x),
        NpyArray::U16(x) => each!(x),
        NpyArray::U32(x) => each!(x),
        NpyArray::U64(x) => each!(x),
        NpyArray::F32(_) | NpyArray::F64(_) => Ok(None),
    }
}

#[cfg(test)]
mod tests {
    //! The NPY reader fuzzed: valid files of every dtype and shape the tools meet, mutated byte
    //! by byte and header field by header field; every result must be an array or an error that
    //! names the file, never a panic or an allocation abort.

    use super::*;
    use ndarray::{Array, IxDyn, ShapeBuilder};
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    fn npy<A: WritableElement + Clone>(shape: &[usize], v: A, fortran: bool) -> Vec<u8> {
        let n: usize = shape.iter().product();
        let data = vec![v; n];
        let a = if fortran {
            Array::from_shape_vec(IxDyn(shape).f(), data).unwrap()
        } else {
            Array::from_shape_vec(IxDyn(shape), data).unwrap()
        };
        let mut out = Vec::new();
        a.write_npy(&mut out).unwrap();
        out
    }

    fn seeds() -> Vec<Vec<u8>> {
        let mut s = Vec::new();
        for shape in [&[0usize][..], &[1], &[7], &[3, 5], &[2, 3, 4], &[1, 0, 3]] {
            s.push(npy(shape, 1.5f32, false));
            s.push(npy(shape, -3i32, false));
            s.push(npy(shape, 9u32, shape.len() > 1));
            s.push(npy(shape, 2.0f64, false));
            s.push(npy(shape, true, false));
            s.push(npy(shape, 7u8, false));
            s.push(npy(shape, 5i64, false));
        }
        s
    }

    /// One random mutation: flip bits, set bytes, truncate, cut or repeat a range, or rewrite a
    /// number inside the header (shape entries and lengths are where the danger is).
    fn mutate(r: &mut StdRng, b: &mut Vec<u8>) {
        match r.random_range(0..7) {
            0 if !b.is_empty() => {
                let i = r.random_range(0..b.len());
                b[i] ^= 1 << r.random_range(0..8);
            }
            1 if !b.is_empty() => {
                let i = r.random_range(0..b.len());
                b[i] = [0u8, 0xff, b'(', b')', b',', b'\'', b'9', b'\n'][r.random_range(0..8)];
            }
            2 => {
                let n = r.random_range(0..=b.len());
                b.truncate(n);
            }
            3 if b.len() > 2 => {
                let a = r.random_range(0..b.len() - 1);
                let e = r.random_range(a..b.len());
                b.drain(a..e);
            }
            4 if !b.is_empty() => {
                let a = r.random_range(0..b.len());
                let chunk: Vec<u8> = b[a..].iter().take(r.random_range(1..64)).copied().collect();
                b.extend(chunk);
            }
            _ => {
                // Replace a run of digits in the header with a small, huge or overflowing size.
                let end = b.len().min(128);
                let digits: Vec<usize> = (10..end).filter(|&i| b[i].is_ascii_digit()).collect();
                if let Some(&i) = digits.get(r.random_range(0..digits.len().max(1))) {
                    let mut j = i;
                    while j < end && b[j].is_ascii_digit() {
                        j += 1;
                    }
                    let with = [
                        "0",
                        "1000000000000",
                        "4611686018427387904",
                        "18446744073709551615",
                        "99999999999999999999999",
                        "-1",
                        "3",
                    ][r.random_range(0..7)];
                    b.splice(i..j, with.bytes());
                }
            }
        }
    }

    #[test]
    fn mutated_npy_files_are_read_or_refused_by_name() {
        let dir = std::env::temp_dir().join(format!("gpgpu-npy-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("fuzz input é.npy");
        let seeds = seeds();
        let mut r = StdRng::seed_from_u64(0x5eed);
        let (mut tried, mut ok) = (0usize, 0usize);
        for round in 0..crate::cli::fuzz::scale(3000) {
            let mut b = seeds[round % seeds.len()].clone();
            for _ in 0..r.random_range(1..4) {
                mutate(&mut r, &mut b);
            }
            std::fs::write(&path, &b).unwrap();
            tried += 1;
            match read_any(&path) {
                Ok(a) => {
                    ok += 1;
                    // What was read is all there: the data the header claims fits the file.
                    let n: usize = a.shape().iter().product();
                    assert!(n <= b.len(), "{n} elements from {} bytes", b.len());
                }
                Err(e) => {
                    let msg = e.to_string();
                    assert!(msg.contains("fuzz input é.npy"), "{msg}");
                }
            }
            if let Err(e) = read_f32(&path) {
                assert!(e.to_string().contains("fuzz input é.npy"), "{e}");
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
        eprintln!("npy fuzz: {tried} inputs, {ok} read");
        assert!(ok > 0 && ok < tried, "the fuzz should hit both outcomes");
    }

    fn find(hay: &[u8], needle: &[u8]) -> usize {
        hay.windows(needle.len()).position(|w| w == needle).unwrap()
    }

    #[test]
    fn headers_claiming_more_than_the_file_holds_are_refused_before_allocating() {
        let mut b = npy(&[4], 1.0f32, false);
        let at = find(&b, b"(4,)");
        b.splice(at..at + 4, b"(1000000000000,)".iter().copied());
        // Keep the header length field right.
        let hlen = u16::from_le_bytes([b[8], b[9]]) as usize + 12;
        b[8..10].copy_from_slice(&(hlen as u16).to_le_bytes());
        let e = check_claim(&b).unwrap_err();
        assert!(
            e.contains("truncated") && e.contains("1000000000000"),
            "{e}"
        );
        // A zero axis before overflowing ones: ndarray-npy would panic in from_shape_vec.
        let mut z = npy(&[1, 0, 3], 1.0f32, false);
        let at = find(&z, b"(1, 0, 3)");
        let huge = b"(0, 4611686018427387904, 4611686018427387904)";
        z.splice(at..at + 9, huge.iter().copied());
        let hlen = u16::from_le_bytes([z[8], z[9]]) as usize + huge.len() - 9;
        z[8..10].copy_from_slice(&(hlen as u16).to_le_bytes());
        let e = check_claim(&z).unwrap_err();
        assert!(e.contains("too large"), "{e}");
        assert!(check_claim(b"").unwrap_err().contains("empty"));
        assert!(
            check_claim(b"PK\x03\x04 not npy")
                .unwrap_err()
                .contains("not an NPY")
        );
    }
}
