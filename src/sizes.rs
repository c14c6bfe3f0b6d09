//! The one parser of sizes and shapes given as text: a size (`1024`, `2^20`), a list of sizes
//! (`1024,2^20`), a shape of two or three sides (`64x64`, `256x256x16`, `64x4`), and values per
//! axis of an array ([`PerAxis`]: spacings). The command line (`--size`, `--sizes`,
//! `--reference`, `--sampling`) and the criterion benches' `*_SIZES` variables all go through
//! it, so they accept the same spellings and say the same things about bad ones.
//!
//! **One rule for axes.** A comma-separated list of values per axis is in the array's axis
//! order, rows first, as NumPy's `shape` and SciPy's `sampling` are: `dy,dx` for an image,
//! `dz,dy,dx` for a volume (x is the last axis, along a row). Or the axes are named, in any order:
//! `x=2,y=0.5`. `WIDTHxHEIGHT` keeps its name's order (width first), as image sizes are written.

/// Why a text is not a whole number of [`whole`]'s spellings.
enum Bad {
    Empty,
    NotANumber,
    NoExponent,
    TooLarge,
}

/// A whole number written out (`1024`) or as a power of two (`2^20`); zero included.
fn whole(t: &str) -> Result<usize, Bad> {
    let t = t.trim();
    if t.is_empty() {
        return Err(Bad::Empty);
    }
    if let Some(k) = t.strip_prefix("2^") {
        let k: u32 = k.parse().map_err(|_| Bad::NoExponent)?;
        return 1usize
            .checked_shl(k)
            .filter(|_| k < usize::BITS - 1)
            .ok_or(Bad::TooLarge);
    }
    t.parse::<usize>().map_err(|e| match e.kind() {
        std::num::IntErrorKind::PosOverflow => Bad::TooLarge,
        _ => Bad::NotANumber,
    })
}

/// A positive whole number, written out (`1024`) or as a power of two (`2^20`).
pub fn parse_size(s: &str) -> Result<usize, String> {
    match whole(s) {
        Ok(0) => Err(format!("{s:?}: a size must be at least 1")),
        Ok(n) => Ok(n),
        Err(Bad::Empty) => {
            Err("an empty size (sizes are comma-separated positive integers)".into())
        }
        Err(Bad::NoExponent) => Err(format!("{s:?} is not a size: after 2^ comes an exponent")),
        Err(Bad::TooLarge) => Err(format!("{s:?} is too large")),
        Err(Bad::NotANumber) => Err(format!(
            "{s:?} is not a size: sizes are positive integers like 1024 or 2^20"
        )),
    }
}

/// Comma-separated sizes ([`parse_size`] each), at least one.
pub fn parse_sizes(s: &str) -> Result<Vec<usize>, String> {
    s.split(',')
        .map(parse_size)
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| format!("{s:?}: {e}"))
}

/// The axes by name, x first: x runs along a row (the array's last axis), y down the rows, z
/// across the slices (the first axis of a volume).
pub const AXES: [&str; 3] = ["x", "y", "z"];

/// The axes of an `ndim`-D array by name, in the array's axis order (`"z,y,x"`).
fn array_order(ndim: usize) -> String {
    AXES[..ndim]
        .iter()
        .rev()
        .copied()
        .collect::<Vec<_>>()
        .join(",")
}

/// Values given per axis of an array, as every option that takes one per axis spells them
/// (see the module docs): in the array's axis order, rows first, or named.
#[derive(Debug, Clone, PartialEq)]
pub enum PerAxis<T> {
    /// In the array's axis order: the last value is x's.
    Ordered(Vec<T>),
    /// By name, indexed x, y, z.
    Named([Option<T>; 3]),
}

impl<T: Copy> PerAxis<T> {
    /// Parses `0.5,2` (the array's order) or `x=2,y=0.5` (named, any order, each axis once),
    /// each value by `value`.
    pub fn parse(s: &str, value: impl Fn(&str) -> Result<T, String>) -> Result<Self, String> {
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        if !parts.iter().any(|p| p.contains('=')) {
            return parts
                .iter()
                .map(|p| value(p))
                .collect::<Result<Vec<_>, _>>()
                .map(PerAxis::Ordered)
                .map_err(|e| format!("{s:?}: {e}"));
        }
        let mut named = [None; 3];
        for part in parts {
            let Some((k, v)) = part.split_once('=') else {
                return Err(format!(
                    "{s:?}: {part:?} names no axis; name every value (x=..,y=..,z=..) or none \
                     (the array's axis order, rows first)"
                ));
            };
            let k = k.trim().to_ascii_lowercase();
            let Some(a) = AXES.iter().position(|&n| n == k) else {
                return Err(format!("{s:?}: {k:?} is not an axis (x, y or z)"));
            };
            if named[a].is_some() {
                return Err(format!("{s:?}: {k} is given twice"));
            }
            named[a] = Some(value(v.trim()).map_err(|e| format!("{s:?}: {k}: {e}"))?);
        }
        Ok(PerAxis::Named(named))
    }

    /// The values for an array of `ndim` axes (1 to 3), x first.
    pub fn xyz(&self, ndim: usize) -> Result<Vec<T>, String> {
        let names = array_order(ndim);
        match self {
            PerAxis::Ordered(v) if v.len() == ndim => Ok(v.iter().rev().copied().collect()),
            PerAxis::Ordered(v) => Err(format!(
                "{} values for a {ndim}D array, which takes {ndim}: {names} (the array's axis \
                 order, rows first, as NumPy and SciPy), or named",
                v.len()
            )),
            PerAxis::Named(n) => {
                if let Some(a) = (ndim..3).find(|&a| n[a].is_some()) {
                    return Err(format!("a {ndim}D array has no {} axis ({names})", AXES[a]));
                }
                (0..ndim)
                    .map(|a| {
                        n[a].ok_or_else(|| {
                            format!("no value for {}: a {ndim}D array takes {names}", AXES[a])
                        })
                    })
                    .collect()
            }
        }
    }
}

/// How a shape is written and what each side may be: `N` sides joined by `x` (either case), each
/// written as [`parse_size`] takes it and within `min..=max`. A shape whose sides are an array's
/// x, y (and z) extents ([`Shape::axes`]) is also taken in the array's axis order (`HEIGHT,WIDTH`,
/// as NumPy's `shape`) or named (`x=WIDTH,y=HEIGHT`), as [`PerAxis`] reads them.
#[derive(Debug, Clone, Copy)]
pub struct Shape<const N: usize> {
    /// The sides' names, as the message spells the form (`["WIDTH", "HEIGHT"]`).
    pub names: [&'static str; N],
    /// A valid example for the message (`"64x64"`).
    pub example: &'static str,
    /// The smallest side.
    pub min: usize,
    /// The largest side.
    pub max: usize,
    /// Whether the sides are the x, y (and z) extents of an array, in that order.
    pub axes: bool,
}

impl<const N: usize> Shape<N> {
    /// Sides named `names`, each from 1 up, with no upper bound.
    pub const fn new(names: [&'static str; N], example: &'static str) -> Self {
        Shape {
            names,
            example,
            min: 1,
            max: usize::MAX,
            axes: false,
        }
    }

    /// The same for sides that are the x, y (and z) extents of an array (`names` width first):
    /// the array's axis order and the named form are taken too.
    pub const fn axes(self) -> Self {
        Shape { axes: true, ..self }
    }

    /// The same with every side at most `max`.
    pub const fn at_most(self, max: usize) -> Self {
        Shape { max, ..self }
    }

    /// The forms the message lists.
    fn forms(&self) -> String {
        let x = self.names.join("x");
        if !self.axes {
            return x;
        }
        let rows_first: Vec<&str> = self.names.iter().rev().copied().collect();
        let named: Vec<String> = self
            .names
            .iter()
            .zip(AXES)
            .map(|(n, a)| format!("{a}={n}"))
            .collect();
        format!(
            "{x}, {} (rows first, as NumPy's shape) or {}",
            rows_first.join(","),
            named.join(",")
        )
    }

    /// Parses `s`, naming the side at fault and its range when one is out of it.
    pub fn parse(&self, s: &str) -> Result<[usize; N], String> {
        let form = || format!("{s:?} is not {} (e.g. {})", self.forms(), self.example);
        let sides: Vec<usize> = if self.axes && s.contains([',', '=']) {
            let per = PerAxis::parse(s, |t| match whole(t) {
                Ok(v) => Ok(v),
                Err(Bad::TooLarge) => Err(format!("{t:?} is too large")),
                Err(_) => Err(format!("{t:?} is not a size")),
            })
            .map_err(|e| format!("{e} ({})", self.forms()))?;
            per.xyz(N)
                .map_err(|e| format!("{s:?}: {e} ({})", self.forms()))?
        } else {
            let parts: Vec<&str> = s.split(['x', 'X']).collect();
            if parts.len() != N {
                return Err(form());
            }
            let mut v = Vec::with_capacity(N);
            for (part, name) in parts.into_iter().zip(self.names) {
                v.push(match whole(part) {
                    Ok(v) => v,
                    Err(Bad::TooLarge) => return Err(format!("{s:?}: {name} is too large")),
                    Err(_) => return Err(form()),
                });
            }
            v
        };
        let mut out = [0; N];
        for ((o, v), name) in out.iter_mut().zip(sides).zip(self.names) {
            if v < self.min || v > self.max {
                return Err(if self.max == usize::MAX {
                    format!("{s:?}: {name} must be at least {}", self.min)
                } else {
                    format!("{s:?}: {name} must be from {} to {}", self.min, self.max)
                });
            }
            *o = v;
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spacing(t: &str) -> Result<f32, String> {
        t.parse().map_err(|_| format!("{t:?} is not a number"))
    }

    #[test]
    fn per_axis_values_are_rows_first_or_named() {
        let p = |s| PerAxis::parse(s, spacing).unwrap();
        // SciPy's sampling=(0.5, 2): rows 0.5 apart, columns 2; x (along a row) first out.
        assert_eq!(p("0.5,2").xyz(2), Ok(vec![2.0, 0.5]));
        assert_eq!(p("x=2,y=0.5").xyz(2), Ok(vec![2.0, 0.5]));
        assert_eq!(p("Y=0.5, x=2").xyz(2), Ok(vec![2.0, 0.5]));
        assert_eq!(p("3,0.5,2").xyz(3), Ok(vec![2.0, 0.5, 3.0]));
        assert_eq!(p("z=3,x=2,y=0.5").xyz(3), Ok(vec![2.0, 0.5, 3.0]));
        assert_eq!(p("7").xyz(1), Ok(vec![7.0]));
        for (s, ndim, needles) in [
            ("1,2,3", 2, &["3 values", "2D", "y,x", "rows first"][..]),
            ("1,2", 3, &["z,y,x"]),
            ("x=1,y=2,z=3", 2, &["no z axis"]),
            ("x=1", 2, &["no value for y"]),
        ] {
            let e = p(s).xyz(ndim).unwrap_err();
            for n in needles {
                assert!(e.contains(n), "{s:?} in {ndim}D: {e} (no {n:?})");
            }
        }
        for (s, needles) in [
            ("x=1,2", &["names no axis"][..]),
            ("w=1", &["not an axis"]),
            ("x=1,X=2", &["x is given twice"]),
            ("x=a", &["x: ", "not a number"]),
            ("1,,2", &["\"\" is not a number"]),
        ] {
            let e = PerAxis::parse(s, spacing).unwrap_err();
            for n in needles {
                assert!(e.contains(n), "{s:?}: {e} (no {n:?})");
            }
        }
    }

    #[test]
    fn sizes_parse_or_say_why_not() {
        assert_eq!(parse_size("1024"), Ok(1024));
        assert_eq!(parse_size(" 2^20 "), Ok(1 << 20));
        for (bad, needle) in [
            ("0", "at least 1"),
            ("abc", "not a size"),
            ("", "empty"),
            ("-5", "not a size"),
            ("2^x", "exponent"),
            ("2^200", "too large"),
            ("1.5", "not a size"),
        ] {
            let e = parse_size(bad).unwrap_err();
            assert!(e.contains(needle), "{bad:?}: {e}");
        }
        assert_eq!(parse_sizes("8, 2^4"), Ok(vec![8, 16]));
        let e = parse_sizes("8,,4").unwrap_err();
        assert!(e.contains("8,,4") && e.contains("empty"), "{e}");
    }

    #[test]
    fn shapes_parse_or_name_the_side_at_fault() {
        let grid = Shape::new(["WIDTH", "HEIGHT"], "64x64").at_most(2048);
        assert_eq!(grid.parse("64x32"), Ok([64, 32]));
        assert_eq!(grid.parse("1X8"), Ok([1, 8]));
        assert_eq!(grid.parse(" 4 x 2^3"), Ok([4, 8]));
        for (bad, needles) in [
            ("64", &["\"64\"", "WIDTHxHEIGHT", "64x64"][..]),
            ("4x", &["WIDTHxHEIGHT"]),
            ("ax4", &["WIDTHxHEIGHT"]),
            ("8xx4", &["WIDTHxHEIGHT"]),
            ("-5x4", &["-5x4", "WIDTHxHEIGHT"]),
            ("16by9", &["16by9", "WIDTHxHEIGHT"]),
            ("0x4", &["0x4", "WIDTH", "from 1 to 2048"]),
            ("4x0", &["HEIGHT", "from 1 to 2048"]),
            ("4096x4", &["WIDTH", "from 1 to 2048"]),
            ("4x2^40", &["HEIGHT", "from 1 to 2048"]),
            ("18446744073709551616x2", &["WIDTH", "too large"]),
        ] {
            let e = grid.parse(bad).unwrap_err();
            for n in needles {
                assert!(e.contains(n), "{bad:?}: {e} (no {n:?})");
            }
        }
        let vol = Shape::new(["WIDTH", "HEIGHT", "DEPTH"], "256x256x16");
        assert_eq!(vol.parse("256x256x16"), Ok([256, 256, 16]));
        assert!(
            vol.parse("256x256")
                .unwrap_err()
                .contains("WIDTHxHEIGHTxDEPTH")
        );
        // Sides that are an array's extents: rows first, or named.
        let image = grid.axes();
        assert_eq!(image.parse("32,64"), Ok([64, 32]));
        assert_eq!(image.parse("x=64,y=32"), Ok([64, 32]));
        assert_eq!(image.parse(" y = 32 , X=64"), Ok([64, 32]));
        assert_eq!(image.parse("64x32"), Ok([64, 32]));
        for (bad, needles) in [
            ("32,64,2", &["3 values", "y,x"][..]),
            ("x=64", &["no value for y"]),
            ("x=64,y=32,z=2", &["no z axis"]),
            ("x=64,x=3", &["twice"]),
            ("x=64,w=3", &["\"w\" is not an axis"]),
            ("x=64,32", &["names no axis"]),
            ("32,0", &["WIDTH", "from 1 to 2048"]),
            ("x=4096,y=1", &["WIDTH", "from 1 to 2048"]),
            ("a,b", &["not a size", "HEIGHT,WIDTH"]),
            ("16by9", &["WIDTHxHEIGHT, HEIGHT,WIDTH", "x=WIDTH,y=HEIGHT"]),
        ] {
            let e = image.parse(bad).unwrap_err();
            for n in needles {
                assert!(e.contains(n), "{bad:?}: {e} (no {n:?})");
            }
        }
        // Not for shapes that are no array's: a comma is just not the form.
        assert!(grid.parse("32,64").is_err());
        let vol = vol.axes();
        assert_eq!(vol.parse("16,256,128"), Ok([128, 256, 16]));
        assert_eq!(vol.parse("z=16,x=128,y=256"), Ok([128, 256, 16]));
        let unbounded = Shape::new(["W", "H"], "1x1");
        assert_eq!(unbounded.parse("100000x100000"), Ok([100_000, 100_000]));
        assert!(
            unbounded
                .parse("0x0")
                .unwrap_err()
                .contains("W must be at least 1")
        );
    }
}
