//! Whole-number arguments whose errors say the range in words ("must be at least 1", "must be
//! from 1 to 1000"), where clap's own range parsers print a Rust range (`not in
//! 1..18446744073709551615`).

use std::fmt::Display;
use std::str::FromStr;

/// Parses a whole number in `min..=max`; the error names the range in words.
fn whole<T>(s: &str, min: T, max: T, unbounded_above: bool) -> Result<T, String>
where
    T: FromStr + PartialOrd + Display + Copy,
{
    let range = if unbounded_above {
        format!("at least {min}")
    } else {
        format!("from {min} to {max}")
    };
    let t = s.trim();
    let digits = t.strip_prefix('+').unwrap_or(t);
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return Err(format!("must be a whole number, {range}"));
    }
    match digits.parse::<T>() {
        Ok(v) if v >= min && v <= max => Ok(v),
        Ok(_) => Err(format!("must be {range}")),
        // Only digits, so it failed by being too large for the type.
        Err(_) if unbounded_above => Err(format!("must be {range}, and is too large")),
        Err(_) => Err(format!("must be {range}")),
    }
}

/// A `u64` of at least `MIN` (clap's `value_parser`).
pub fn u64_at_least<const MIN: u64>(s: &str) -> Result<u64, String> {
    whole(s, MIN, u64::MAX, true)
}

/// A `u32` from `MIN` to `MAX` (clap's `value_parser`).
pub fn u32_in<const MIN: u32, const MAX: u32>(s: &str) -> Result<u32, String> {
    whole(s, MIN, MAX, false)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_are_said_in_words() {
        assert_eq!(u64_at_least::<1>("40"), Ok(40));
        assert_eq!(u64_at_least::<1>(" +7 "), Ok(7));
        assert_eq!(u64_at_least::<1>("0"), Err("must be at least 1".into()));
        assert_eq!(
            u64_at_least::<1>("-3"),
            Err("must be a whole number, at least 1".into())
        );
        assert_eq!(
            u64_at_least::<1>("99999999999999999999"),
            Err("must be at least 1, and is too large".into())
        );
        assert_eq!(u32_in::<1, 1000>("1000"), Ok(1000));
        assert_eq!(
            u32_in::<1, 1000>("1001"),
            Err("must be from 1 to 1000".into())
        );
        assert_eq!(
            u32_in::<1, 1000>("99999999999"),
            Err("must be from 1 to 1000".into())
        );
        assert_eq!(
            u32_in::<1, 1000>("2.5"),
            Err("must be a whole number, from 1 to 1000".into())
        );
        for bad in ["0", "", "x", "1e3", "-0"] {
            let e = u32_in::<1, 1000>(bad).unwrap_err();
            assert!(!e.contains(".."), "{bad}: {e}");
        }
    }
}
