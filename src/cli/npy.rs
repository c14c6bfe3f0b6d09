//! NPY input and output for the kernel subcommands: dtype dispatch, clear errors naming the file,
//! and outputs written to a temporary name and moved into place (never over an existing file
//! unless forced).

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use ndarray::{ArrayD, ArrayView, Dimension};
use ndarray_npy::{ReadNpyError, ReadNpyExt, WritableElement, WriteNpyExt};

use super::CliResult;

/// An NPY array of one of the element types the kernels take.
pub enum NpyArray {
    /// float32 (`<f4` or `>f4`).
    F32(ArrayD<f32>),
    /// int32.
    I32(ArrayD<i32>),
    /// uint32.
    U32(ArrayD<u32>),
}

impl NpyArray {
    /// The NumPy dtype name.
    pub fn dtype(&self) -> &'static str {
        match self {
            NpyArray::F32(_) => "float32",
            NpyArray::I32(_) => "int32",
            NpyArray::U32(_) => "uint32",
        }
    }

    /// The array's shape.
    pub fn shape(&self) -> &[usize] {
        match self {
            NpyArray::F32(a) => a.shape(),
            NpyArray::I32(a) => a.shape(),
            NpyArray::U32(a) => a.shape(),
        }
    }
}

/// The elements of `a` in C (row-major) order, whatever the file's order.
pub fn flat<T: Copy>(a: &ArrayD<T>) -> Vec<T> {
    match a.as_slice() {
        Some(s) => s.to_vec(),
        None => a.iter().copied().collect(),
    }
}

fn read_as<T: ndarray_npy::ReadableElement>(path: &Path) -> Result<ArrayD<T>, ReadNpyError> {
    let f = File::open(path).map_err(ReadNpyError::Io)?;
    ArrayD::<T>::read_npy(std::io::BufReader::new(f))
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

/// Reads an NPY file of float32, int32 or uint32.
pub fn read_any(path: &Path) -> CliResult<NpyArray> {
    let descr = match read_as::<f32>(path) {
        Ok(a) => return Ok(NpyArray::F32(a)),
        Err(ReadNpyError::WrongDescriptor(d)) => d,
        Err(e) => return Err(explain(path, e).into()),
    };
    match read_as::<i32>(path) {
        Ok(a) => return Ok(NpyArray::I32(a)),
        Err(ReadNpyError::WrongDescriptor(_)) => {}
        Err(e) => return Err(explain(path, e).into()),
    }
    match read_as::<u32>(path) {
        Ok(a) => Ok(NpyArray::U32(a)),
        Err(ReadNpyError::WrongDescriptor(_)) => Err(format!(
            "{}: unsupported dtype {descr} (supported: float32, int32, uint32)",
            path.display()
        )
        .into()),
        Err(e) => Err(explain(path, e).into()),
    }
}

/// Reads an NPY file that must hold float32.
pub fn read_f32(path: &Path) -> CliResult<ArrayD<f32>> {
    match read_as::<f32>(path) {
        Ok(a) => Ok(a),
        Err(ReadNpyError::WrongDescriptor(d)) => Err(format!(
            "{}: unsupported dtype {d} (this needs float32)",
            path.display()
        )
        .into()),
        Err(e) => Err(explain(path, e).into()),
    }
}

/// Refuses an output path early (before any work): an existing file without `force`, or a missing
/// directory.
pub fn check_output(out: &Path, force: bool) -> CliResult<()> {
    if out.is_dir() {
        return Err(format!("{}: is a directory, not an output file", out.display()).into());
    }
    gpgpu::fsutil::check_overwrite(out, force)?;
    let dir = parent(out);
    if !dir.is_dir() {
        return Err(format!(
            "{}: directory {} does not exist",
            out.display(),
            dir.display()
        )
        .into());
    }
    Ok(())
}

fn parent(p: &Path) -> PathBuf {
    match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Writes `a` to `out` through a temporary file in the same directory, so that a reader never sees
/// a half-written file; an existing `out` is replaced only when `force` is set.
pub fn write_atomic<A: WritableElement, D: Dimension>(
    out: &Path,
    a: ArrayView<'_, A, D>,
    force: bool,
) -> CliResult<()> {
    check_output(out, force)?;
    let tmp = gpgpu::fsutil::temp_name(out);
    let written = File::create(&tmp)
        .map_err(|e| e.to_string())
        .and_then(|f| a.write_npy(BufWriter::new(f)).map_err(|e| e.to_string()));
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(format!("{}: cannot write: {e}", out.display()).into());
    }
    let placed = if force {
        std::fs::rename(&tmp, out)
    } else {
        // A hard link fails if `out` appeared meanwhile, where a rename would silently replace it.
        match std::fs::hard_link(&tmp, out) {
            Ok(()) => std::fs::remove_file(&tmp),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                let _ = std::fs::remove_file(&tmp);
                gpgpu::fsutil::check_overwrite(out, false)?;
                return Err(format!("{}: appeared while writing", out.display()).into());
            }
            // Filesystems without hard links: fall back to a checked rename.
            Err(_) if !out.exists() => std::fs::rename(&tmp, out),
            Err(e) => Err(e),
        }
    };
    placed.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        format!("{}: cannot move the output into place: {e}", out.display()).into()
    })
}
