//! NPY headers checked before they are trusted, for every reader of NPY files (height maps
//! here, the CLI's arrays): ndarray-npy allocates what a header claims before reading a byte.

/// What an NPY header claims, read without trusting it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Claim {
    /// The shape.
    pub shape: Vec<u64>,
    /// Bytes per element (from the descriptor's digits; 1 when it has none).
    pub item: u64,
    /// Bytes after the header.
    pub data: u64,
}

/// Checks an NPY file's header against its size before anything is allocated: ndarray-npy
/// allocates the element count the header claims before it reads a byte (so a 100-byte file
/// claiming 10^12 elements aborts the process), and panics on shapes whose nonzero axes overflow
/// after a zero one. Errors here are phrased for the file.
pub fn check_claim(bytes: &[u8]) -> Result<Claim, String> {
    const MAGIC: &[u8] = b"\x93NUMPY";
    if bytes.is_empty() {
        return Err("empty file, not an NPY array".into());
    }
    if bytes.len() < 10 || &bytes[..6] != MAGIC {
        return Err("not an NPY file (no \\x93NUMPY magic)".into());
    }
    let (hlen, start): (usize, usize) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        v => return Err(format!("not an NPY file (unknown format version {v})")),
    };
    let Some(header) = bytes.get(start..start.saturating_add(hlen)) else {
        return Err("truncated NPY file: the header is cut short".into());
    };
    let header = String::from_utf8_lossy(header);
    let value_of = |key: &str| -> Option<&str> {
        let at = header
            .find(&format!("'{key}'"))
            .or_else(|| header.find(&format!("\"{key}\"")))?;
        let rest = &header[at + key.len() + 2..];
        Some(rest.trim_start().strip_prefix(':')?.trim_start())
    };
    let shape_text = value_of("shape")
        .and_then(|r| r.strip_prefix('('))
        .and_then(|r| r.split_once(')'))
        .map(|(inside, _)| inside)
        .ok_or("malformed NPY header: no shape tuple")?;
    let mut shape = Vec::new();
    for part in shape_text
        .split(',')
        .map(str::trim)
        .filter(|p| !p.is_empty())
    {
        let n: u64 = part
            .trim_end_matches(['L', 'l'])
            .parse()
            .map_err(|_| format!("malformed NPY header: shape entry {part:?} is not a size"))?;
        shape.push(n);
    }
    let item = value_of("descr")
        .and_then(|r| {
            let q = r.chars().next().filter(|c| *c == '\'' || *c == '"')?;
            let body = &r[1..];
            let end = body.find(q)?;
            let digits: String = body[..end]
                .chars()
                .rev()
                .take_while(|c| c.is_ascii_digit())
                .collect::<Vec<_>>()
                .into_iter()
                .rev()
                .collect();
            digits.parse::<u64>().ok()
        })
        .unwrap_or(1)
        .max(1);
    let data = (bytes.len() - start - hlen) as u64;
    // The nonzero axes must fit memory even when another axis is zero.
    let nonzero: Option<u64> = shape
        .iter()
        .filter(|&&n| n > 0)
        .try_fold(item, |acc, &n| acc.checked_mul(n));
    match nonzero {
        Some(b) if b <= isize::MAX as u64 => {}
        _ => {
            return Err(format!(
                "the NPY header's shape {shape:?} is too large to exist"
            ));
        }
    }
    let claimed = if shape.contains(&0) {
        0
    } else {
        nonzero.unwrap_or(0)
    };
    if claimed > data {
        return Err(format!(
            "truncated NPY file: the header says shape {shape:?} ({claimed} bytes of data), the file has {data}"
        ));
    }
    Ok(Claim { shape, item, data })
}

/// An NPY array of any NumPy numeric dtype or bool, as the file holds it: the one dtype
/// dispatch of every NPY reader (height maps here, the CLI's arrays).
#[derive(Debug, Clone, PartialEq)]
pub enum AnyArray {
    /// float32.
    F32(ndarray::ArrayD<f32>),
    /// float64, NumPy's default float.
    F64(ndarray::ArrayD<f64>),
    /// int8.
    I8(ndarray::ArrayD<i8>),
    /// int16.
    I16(ndarray::ArrayD<i16>),
    /// int32.
    I32(ndarray::ArrayD<i32>),
    /// int64, NumPy's default integer.
    I64(ndarray::ArrayD<i64>),
    /// uint8.
    U8(ndarray::ArrayD<u8>),
    /// uint16.
    U16(ndarray::ArrayD<u16>),
    /// uint32.
    U32(ndarray::ArrayD<u32>),
    /// uint64.
    U64(ndarray::ArrayD<u64>),
    /// bool.
    Bool(ndarray::ArrayD<bool>),
}

/// The dtypes [`read_any`] takes, as NumPy names them.
pub const DTYPES: &str =
    "float32, float64, int8, int16, int32, int64, uint8, uint16, uint32, uint64, bool";

/// Applies `$f` to the array inside an [`AnyArray`], whatever its element type.
#[macro_export]
macro_rules! with_any_array {
    ($a:expr, $x:ident => $f:expr) => {
        match $a {
            $crate::npy::AnyArray::F32($x) => $f,
            $crate::npy::AnyArray::F64($x) => $f,
            $crate::npy::AnyArray::I8($x) => $f,
            $crate::npy::AnyArray::I16($x) => $f,
            $crate::npy::AnyArray::I32($x) => $f,
            $crate::npy::AnyArray::I64($x) => $f,
            $crate::npy::AnyArray::U8($x) => $f,
            $crate::npy::AnyArray::U16($x) => $f,
            $crate::npy::AnyArray::U32($x) => $f,
            $crate::npy::AnyArray::U64($x) => $f,
            $crate::npy::AnyArray::Bool($x) => $f,
        }
    };
}

impl AnyArray {
    /// The NumPy dtype name.
    pub fn dtype(&self) -> &'static str {
        match self {
            AnyArray::F32(_) => "float32",
            AnyArray::F64(_) => "float64",
            AnyArray::I8(_) => "int8",
            AnyArray::I16(_) => "int16",
            AnyArray::I32(_) => "int32",
            AnyArray::I64(_) => "int64",
            AnyArray::U8(_) => "uint8",
            AnyArray::U16(_) => "uint16",
            AnyArray::U32(_) => "uint32",
            AnyArray::U64(_) => "uint64",
            AnyArray::Bool(_) => "bool",
        }
    }

    /// The array's shape.
    pub fn shape(&self) -> &[usize] {
        with_any_array!(self, x => x.shape())
    }

    /// Whether the dtype is an integer or bool (its values exact in `i128`).
    pub fn is_integer(&self) -> bool {
        !matches!(self, AnyArray::F32(_) | AnyArray::F64(_))
    }

    /// Each element as f64 (exact for every dtype but 64-bit integers past 2^53), C order.
    pub fn to_f64(&self) -> Vec<f64> {
        match self {
            AnyArray::F32(x) => x.iter().map(|&v| v as f64).collect(),
            AnyArray::F64(x) => x.iter().copied().collect(),
            AnyArray::I8(x) => x.iter().map(|&v| v as f64).collect(),
            AnyArray::I16(x) => x.iter().map(|&v| v as f64).collect(),
            AnyArray::I32(x) => x.iter().map(|&v| v as f64).collect(),
            AnyArray::I64(x) => x.iter().map(|&v| v as f64).collect(),
            AnyArray::U8(x) => x.iter().map(|&v| v as f64).collect(),
            AnyArray::U16(x) => x.iter().map(|&v| v as f64).collect(),
            AnyArray::U32(x) => x.iter().map(|&v| v as f64).collect(),
            AnyArray::U64(x) => x.iter().map(|&v| v as f64).collect(),
            AnyArray::Bool(x) => x.iter().map(|&v| v as u8 as f64).collect(),
        }
    }

    /// Whether each element is nonzero (NaN is; -0.0 is not), C order: a mask as NumPy's
    /// `x != 0` and SciPy's morphology read one.
    pub fn nonzero(&self) -> Vec<bool> {
        match self {
            AnyArray::F32(x) => x.iter().map(|&v| v != 0.0).collect(),
            AnyArray::F64(x) => x.iter().map(|&v| v != 0.0).collect(),
            AnyArray::Bool(x) => x.iter().copied().collect(),
            other => other.to_f64().into_iter().map(|v| v != 0.0).collect(),
        }
    }
}

/// Reads an NPY array of any dtype [`AnyArray`] holds. Check the header with [`check_claim`]
/// first: ndarray-npy allocates what it claims. A dtype none of them is comes back as
/// `WrongDescriptor` with the file's descriptor.
pub fn read_any(bytes: &[u8]) -> Result<AnyArray, ndarray_npy::ReadNpyError> {
    use ndarray_npy::{ReadNpyError, ReadNpyExt};
    macro_rules! attempt {
        ($t:ty, $v:ident) => {
            match ndarray::ArrayD::<$t>::read_npy(bytes) {
                Ok(a) => return Ok(AnyArray::$v(a)),
                Err(ReadNpyError::WrongDescriptor(d)) => d,
                Err(e) => return Err(e),
            }
        };
    }
    attempt!(f32, F32);
    attempt!(f64, F64);
    attempt!(i8, I8);
    attempt!(i16, I16);
    attempt!(i32, I32);
    attempt!(i64, I64);
    attempt!(u8, U8);
    attempt!(u16, U16);
    attempt!(u32, U32);
    attempt!(u64, U64);
    let d = attempt!(bool, Bool);
    Err(ReadNpyError::WrongDescriptor(d))
}
