//! The one parser of sizes and shapes given as text: a size (`1024`, `2^20`), a list of sizes
//! (`1024,2^20`) and a shape of two or three sides (`64x64`, `256x256x16`, `64x4`). The command
//! line (`--size`, `--sizes`, `--reference`) and the criterion benches' `*_SIZES` variables all
//! go through it, so they accept the same spellings and say the same things about bad ones.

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

/// How a shape is written and what each side may be: `N` sides joined by `x` (either case), each
/// written as [`parse_size`] takes it and within `min..=max`.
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
}

impl<const N: usize> Shape<N> {
    /// Sides named `names`, each from 1 up, with no upper bound.
    pub const fn new(names: [&'static str; N], example: &'static str) -> Self {
        Shape {
            names,
            example,
            min: 1,
            max: usize::MAX,
        }
    }

    /// The same with every side at most `max`.
    pub const fn at_most(self, max: usize) -> Self {
        Shape { max, ..self }
    }

    /// Parses `s`, naming the side at fault and its range when one is out of it.
    pub fn parse(&self, s: &str) -> Result<[usize; N], String> {
        let form = || {
            format!(
                "{s:?} is not {} (e.g. {})",
                self.names.join("x"),
                self.example
            )
        };
        let parts: Vec<&str> = s.split(['x', 'X']).collect();
        if parts.len() != N {
            return Err(form());
        }
        let mut out = [0; N];
        for ((o, part), name) in out.iter_mut().zip(parts).zip(self.names) {
            let v = match whole(part) {
                Ok(v) => v,
                Err(Bad::TooLarge) => return Err(format!("{s:?}: {name} is too large")),
                Err(_) => return Err(form()),
            };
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
